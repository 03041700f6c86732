"""Play a scenario's host role alone against the controller of a real testbed, judged from the bus.

Run a scenario (hil/scenarios/NAME.scn, or a .scn file) on a live rig: the
controller and the testbed's own nodes on --bus, the rig's SYNC master
running. Nothing is simulated: the commands go through the controller's
pre-flight, and the verdict comes from what the bus shows (docs/hil.md "A
real rig"). The stand-in for a rig in tests is `tandem_hil plant`.

  rig run identify --bus socketcan:can0 --capture id.log     then: calibrate id.log --out cal.csv
  rig run step-force --bus hub:127.0.0.1:29536 --set scenario.force=1.5

Every option of tandem_hil rig is taken (rig run --help lists them). Exit: 0
passed, 1 failed, 2 bad input, 3 the bus broke, 4 refused up front.
"""
import subprocess

from tandem_tools import cli, paths


def run(a):
    if a.help:
        own = subprocess.run([str(paths.HIL), "rig", "--help"], capture_output=True, text=True).stdout.splitlines()
        print(f"usage: {cli.prog('rig run')} SCENARIO --bus URL [options]\n"
              "  SCENARIO: a name in hil/scenarios (" + ", ".join(paths.scenario_names()) + ") or a .scn file\n" +
              "\n".join(own[1:]))
        return 0
    sc, opts = paths.scenario_args("rig run", a.rest)
    cli.exec_program([str(paths.HIL), "rig", str(sc), *opts])


def add_parser(sub):
    p = cli.add_parser(sub, "rig", __doc__)
    verbs = p.add_subparsers(dest="what", metavar="WHAT", required=True)
    r = verbs.add_parser("run", add_help=False, allow_abbrev=False, help="run a scenario on a live rig",
                         usage="%(prog)s SCENARIO --bus URL [options] (--help lists the options)")
    r.add_argument("-h", "--help", action="store_true")
    r.set_defaults(func=run, passthrough=True)
