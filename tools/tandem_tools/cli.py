"""What every command-line front end does at its end."""
import os
import sys


def run(main):
    """exit with main()'s code; a SystemExit carrying a message (bad input, said
    as one line) exits 2 with the message on stderr, never a traceback"""
    try:
        sys.exit(main())
    except BrokenPipeError:
        # the reader went away (| head): what it took was right, the rest is not wanted
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        sys.exit(0)
    except SystemExit as e:
        if isinstance(e.code, str):
            print(e.code, file=sys.stderr)
            sys.exit(2)
        raise
