"""Print the firmware parameter file (ctl.* and model.*) a run used, from its LCM log.

  python -m tandem_tools.fwparams RUN.lcm > fw.params
"""
import sys

from tandem_tools import lcmlog


def main(path):
    msgs, _ = lcmlog.read(path)
    if "TANDEM_PARAMS" not in msgs:
        print(f"fwparams: {path} holds no TANDEM_PARAMS", file=sys.stderr)
        return 2
    p = msgs["TANDEM_PARAMS"][0]
    for name, value in zip(p.names, p.values):
        if name.startswith(("ctl.", "model.")):
            print(f"{name} {value!r}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
