"""What the calibration tests share: a testbed off nominal (the truth), the
controller's nominal model, what each fitted parameter really is, the issue's
bounds, and a run of tandem_calibrate."""
import json
import subprocess
import sys

from conftest import BUILD, ROOT, run_hil
from tandem_tools.offnominal import NOMINAL, TRUTH, sets, truth_values  # noqa: F401  (the tests' testbed)

CAL = BUILD / "calibration" / "tandem_calibrate"
CLI = [sys.executable, "-m", "tandem_tools", "calibrate"]

# the bounds on each parameter's error
BOUND = {"k": 0.01, "W": 0.03, "M": 0.03, "c": 0.10, "viscous": 0.10, "coulomb": 0.15}
# the bounds a calibration from a designed recording is held to (docs/calibration.md; tandem_calibrate's own)
HELD_TO = {"k": 0.005, "W": 0.02, "M": 0.02, "c": 0.05, "viscous": 0.05, "coulomb": 0.10}

# stiff springs on a light payload (the payload's own mode near 26 Hz), little damping, other gains and squeeze
STIFF_LIGHT = {"plant.payload_mass": 0.15, "plant.k1": 2500, "plant.k2": 4000, "plant.c1": 1, "plant.c2": 3,
               "ctl.kpmd": 2500, "ctl.kvmd": 100, "ctl.kp1d": 40000, "ctl.kv1d": 400, "ctl.kp2d": 40000,
               "ctl.kv2d": 400, "ctl.f_in": 4, "ctl.alloc": 0.6}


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
