"""Chapter 2: two arms with elastic tips holding one object, analysed.

Chapter 2 of the thesis: the analysis of two arms with elastic tips
holding one object, from a JSON description (examples/kin/): elastic and
rigid directions, the shared elastic dimension, the closed loop's degrees of
freedom and the object's mobility, conditions (1) and (2).
"""

from tandem_tools import cli, paths


def run(a):
    cmd = [str(paths.KIN), "analyze", a.file] + (["--json", a.json] if a.json else [])
    cli.exec_program(cmd)


def add_parser(sub):
    p = cli.add_parser(sub, "kin", __doc__)
    verbs = p.add_subparsers(dest="what", metavar="WHAT", required=True)
    r = verbs.add_parser("analyze", help="analyse one description (JSON)")
    r.add_argument("file", metavar="FILE", help="a JSON description of the two arms and the object")
    cli.add_json(r, "the analysis")
    r.set_defaults(func=run)
