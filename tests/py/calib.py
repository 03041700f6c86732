"""What the calibration tests share: a testbed off nominal (the truth), the
controller's nominal model, what each fitted parameter really is, the issue's
bounds, and a run of tandem_calibrate."""
import json
import subprocess
import sys

from conftest import BUILD, ROOT, run_hil
from tandem_tools.offnominal import HELD_TO, NOMINAL, TESTBEDS, TRUTH, sets, truth_values  # noqa: F401

CAL = BUILD / "calibration" / "tandem_calibrate"
CLI = [sys.executable, "-m", "tandem_tools", "calibrate"]

# the bounds on each parameter's error
BOUND = {"k": 0.01, "W": 0.03, "M": 0.03, "c": 0.10, "viscous": 0.10, "coulomb": 0.15}
STIFF_LIGHT = TESTBEDS["stiff-light"]


def bound(key):
    name = key.split(".")[1].rstrip("12")
    return BOUND[name]


def calibrate(path, *args):
    # one thread: beside the other test worker's real-time runs (an output-error fit on all cores once
    # starved a rig run on the hub into a fault)
    p = subprocess.run([str(CAL), str(path), "--json", "-", "--quiet", "--threads", "1", *args], capture_output=True,
                       text=True, timeout=600)
    j = json.loads(p.stdout[p.stdout.index("{"):]) if "{" in p.stdout else None
    return p, j


def identify_and_calibrate(d, bed, *args):
    """identify on testbed `bed` with the controller on the nominal model (in folder d), then the fit with
    args, which must give every parameter (exit 0): the fit's process and JSON"""
    r = run_hil(d, "identify", "--bus", "inproc", *sets(bed), *sets(NOMINAL))
    assert r.rc == 0, r.out
    p, j = calibrate(r.log, *args)
    assert p.returncode == 0, p.stdout + p.stderr
    return p, j
