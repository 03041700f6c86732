"""Run a HIL scenario against the controller firmware, with its report.

Run a HIL scenario (hil/scenarios/NAME.scn, or a .scn file) against the
controller firmware on the simulated two-axis testbed, and print its report.

  hil run transport                           the main job
  hil run step-force --set plant.k1=600 --plot out/

Every option of tandem_hil run is taken (hil run --help lists them); --plot
DIR draws the run's picture (./tandem log plot) from its log, written into
DIR unless --log names one. Exit: 0 passed, 1 figures out of tolerance, 2 bad
input, 3 the run broke, 4 refused up front.
"""
import subprocess
import sys
from pathlib import Path

from tandem_tools import cli, paths


def run(a):
    if a.help:
        own = subprocess.run([str(paths.HIL), "--help"], capture_output=True, text=True).stdout.splitlines()
        start = next((k for k, line in enumerate(own) if line.startswith("  Runs a scenario")), 0)
        print(f"usage: {cli.prog('hil run')} SCENARIO [options] [--plot DIR]\n"
              "  SCENARIO: a name in hil/scenarios (" + ", ".join(paths.scenario_names()) + ") or a .scn file\n"
              "  --plot DIR             the run's picture (log plot) in DIR, from --log or a log written there\n" +
              "\n".join(own[start:]))
        return 0
    sc, opts = paths.scenario_args("hil run", a.rest)
    log = a.log
    if a.plot:
        try:
            Path(a.plot).mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise SystemExit(f"hil run: --plot {a.plot}: cannot make that folder ({e.strerror})")
        log = log or str(Path(a.plot) / f"{sc.stem}.lcm")
    cmd = [str(paths.HIL), "run", str(sc), *opts] + (["--log", log] if log else [])
    if not a.plot:
        cli.exec_program(cmd)
    rc = subprocess.call(cmd)
    if Path(log).is_file():
        drawn = subprocess.call([sys.executable, "-m", "tandem_tools", "log", "plot", log, "--out", a.plot])
        if drawn != 0 and rc == 0:
            return drawn  # the run passed, but its picture was lost (said above): not a whole success
    return rc


def add_parser(sub):
    p = cli.add_parser(sub, "hil", __doc__)
    verbs = p.add_subparsers(dest="what", metavar="WHAT", required=True)
    r = verbs.add_parser("run", add_help=False, allow_abbrev=False, help="run a scenario and judge it",
                         usage="%(prog)s SCENARIO [options] [--plot DIR] (--help lists the options)")
    r.add_argument("-h", "--help", action="store_true")
    r.add_argument("--plot", metavar="DIR")
    r.add_argument("--log", metavar="FILE")
    r.set_defaults(func=run, passthrough=True)
