"""Tandem's host tools, one verb each: python -m tandem_tools VERB [...]
(./tandem VERB does the same, after it has set up and built what is missing)."""
import sys

from tandem_tools import cli, commands


def parser():
    ap = cli.Parser(prog=cli.prog(), description=__doc__)
    sub = ap.add_subparsers(dest="verb", metavar="VERB", required=True)
    for mod in commands.modules():
        mod.add_parser(sub)
    return ap


def main(argv=None):
    ap = parser()
    a, rest = ap.parse_known_args(sys.argv[1:] if argv is None else argv)
    if rest and not getattr(a, "passthrough", False):
        ap.error(f"{a.verb}: unrecognized arguments: {' '.join(rest)}")
    a.rest = rest
    return a.func(a)


if __name__ == "__main__":
    cli.run(main)
