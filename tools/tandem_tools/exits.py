"""The exit statuses of every Tandem program and verb (host/tandem_exit.h,
mirrored here; a test holds the two equal)."""
OK = 0          # done: passed, fitted, flashed, written
FAILED = 1      # done, and the verdict is no (a figure out of tolerance, a parameter not identified, ...)
BAD_INPUT = 2   # bad input, said in one line; nothing done
BROKE = 3       # the run broke or nothing answered
REFUSED = 4     # refused up front, with the reason

NAMES = {OK: "ok", FAILED: "failed", BAD_INPUT: "bad input", BROKE: "broke", REFUSED: "refused"}
