"""What every verb shares: one argument parser whose errors are one line
(exit 2), one end (a SystemExit with a message is bad input: exit 2, the
message on stderr, never a traceback), and the --json FILE|- convention."""
import argparse
import json
import os
import sys
from pathlib import Path

from tandem_tools import exits, paths


class Parser(argparse.ArgumentParser):
    """argparse, whose usage errors are one line naming the verb (exit 2)"""

    def error(self, message):
        sys.stderr.write(f"{self.prog}: {message} (--help tells more)\n")
        sys.exit(exits.BAD_INPUT)


def prog(verb=""):
    """how the user called the tool: ./tandem VERB, or python -m tandem_tools VERB"""
    base = os.environ.get("TANDEM_PROG", "python -m tandem_tools")
    return f"{base} {verb}".strip()


def verb():
    """the verb this process runs, for a message that has no other name to give"""
    words = [w for w in sys.argv[1:] if not w.startswith("-")]
    return prog(words[0] if words else "")


def add_parser(sub, verb, doc, **kw):
    """a verb's parser from its module's docstring: the first paragraph is the
    one-line help and the description, the rest the epilog"""
    head, _, rest = doc.strip().partition("\n\n")
    return sub.add_parser(verb, help=" ".join(head.split()), description=head,
                          epilog=rest or None, formatter_class=argparse.RawDescriptionHelpFormatter, **kw)


def add_json(parser, what="the result"):
    parser.add_argument("--json", metavar="FILE|-", help=f"write {what} as JSON to FILE (- for stdout, instead of "
                        "the text)")


def writable(path, option):
    """refuse an unwritable output before the work starts (its folder is made)"""
    if path in (None, "-"):
        return
    p = Path(path)
    try:
        blocked = next((q for q in p.parents if q.exists() and not q.is_dir()), None)
        if blocked is not None:
            raise NotADirectoryError(20, f"'{blocked}' is not a folder")
        p.parent.mkdir(parents=True, exist_ok=True)
        if p.is_dir():
            raise IsADirectoryError(21, "is a folder")
        existed = p.exists()
        with open(p, "a"):
            pass
        if not existed:
            p.unlink()  # nothing is left where nothing will be written (the work may still fail)
    except OSError as e:
        raise SystemExit(f"{option} {path}: cannot write there ({e.strerror})")


def finite_float(text):
    """an argparse type: a finite number (nan and inf are refused as a usage error)"""
    import math
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"needs a number, not '{text}'")
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"needs a finite number, not '{text}'")
    return v


def write_json(path, obj, who):
    """--json FILE|-: the object as JSON; a write that fails is one line (exit 2), nothing half-said"""
    text = json.dumps(obj, indent=1) + "\n"
    if path == "-":
        sys.stdout.write(text)
        sys.stdout.flush()
        return
    try:
        with open(path, "w") as f:
            f.write(text)
    except OSError as e:
        raise SystemExit(f"{who}: cannot write '{path}' ({e.strerror})")


def text_out(json_path):
    """where the verb's text goes: stdout, unless the JSON does (--json -)"""
    return sys.stderr if json_path == "-" else sys.stdout


def exec_program(cmd):
    """become the program cmd[0] with its arguments (a built binary: said in one line where it is not)"""
    if not Path(cmd[0]).is_file():
        raise FileNotFoundError(2, "not built", str(cmd[0]))
    sys.stdout.flush()
    os.execv(cmd[0], [str(c) for c in cmd])


def stdout_whole():
    """stdout takes what waits for it (False: it is lost, a full disk under a redirection)"""
    try:
        sys.stdout.flush()
        return True
    except OSError:
        return False


def run(main, argv=None):
    """exit with main()'s code; a SystemExit carrying a message (bad input, said
    as one line) exits 2 with the message on stderr, never a traceback"""
    try:
        code = main(argv)
        sys.stdout.flush()  # a redirection onto a full disk fails here: said, not lost (OSError below)
        sys.exit(code)
    except BrokenPipeError:
        # the reader went away (| head): what it took was right, the rest is not wanted
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        sys.exit(exits.OK)
    except KeyboardInterrupt:
        print(f"{prog()}: interrupted", file=sys.stderr)
        sys.exit(130)
    except ConnectionError as e:  # a bus or a server that nothing answers on: broke, said in one line
        print(f"{verb()}: {e}", file=sys.stderr)
        sys.exit(exits.BROKE)
    except OSError as e:  # a file or folder that cannot be read, written or run: bad input, one line
        if isinstance(e, FileNotFoundError) and str(e.filename or "").startswith(str(paths.BUILD)):
            print(f"{verb()}: {e.filename} is not built (./tandem build makes it)", file=sys.stderr)
            sys.exit(exits.BAD_INPUT)
        if e.filename is None and not stdout_whole():  # a full disk under a redirection: the output is lost
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            print(f"{verb()}: the output did not all reach stdout ({e.strerror or e})", file=sys.stderr)
            sys.exit(exits.BROKE)
        if e.filename is None:
            print(f"{verb()}: {e.strerror or e}", file=sys.stderr)
            sys.exit(exits.BAD_INPUT)
        print(f"{verb()}: '{e.filename}': {e.strerror or e}", file=sys.stderr)
        sys.exit(exits.BAD_INPUT)
    except SystemExit as e:
        if isinstance(e.code, str):
            print(e.code, file=sys.stderr)
            sys.exit(exits.BAD_INPUT)
        raise
