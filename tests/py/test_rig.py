"""A real rig driven from its bus: `./tandem rig run` plays the HIL's host role alone against a live
controller, with no plant truth: each cycle is the bus's (from one SYNC to the next), the verdict comes from
what the bus shows, and the recording is what a bench records (a candump -l capture). The rig here is
`tandem_hil plant` (the simulated testbed as plant nodes and SYNC master on the wall clock) with a controller
process started by hand on the same hub: the stand-in for a real testbed, whose truth the rig never reads.
The operator's push of step-force is the plant's --push."""
import json
import re
import subprocess
import sys

import pytest

from calib import CAL, bound
from conftest import BUILD, FIFO, HIL, ROOT, ctl
from tandem_tools import paramcsv
from tandem_tools.offnominal import TRUTH, sets, truth_values

# The testbed 10-40 % off params.csv's nominal values (the calibration tests' one, with spring 2 stiffer
# instead of softer: with half shares (ctl.alloc 0.5) a nominal model then sets the wrong compliance, see
# below), and the controller on the nominal model.
RIG = dict(TRUTH, **{"plant.k2": 1440})
K_NOMINAL = (800, 1200)
PUSH, HOLD = 1.5, 5  # N; s of step-force's hold: the push comes 2.5 s after the stand goes, then settles


def rig_run(tmp_path, url, scenario, *args, name="rig"):
    report = tmp_path / f"{name}.json"
    p = subprocess.run([sys.executable, "-m", "tandem_tools", "rig", "run", scenario, "--bus", url,
                        "--json", str(report), "--quiet", *map(str, args)],
                       capture_output=True, text=True, timeout=300, cwd=ROOT)
    return p, (json.loads(report.read_text()) if report.exists() else None)


class Rig:
    """a hub and a controller started by hand on it (the nominal model), and the testbed's plant nodes,
    started again for each part of a test as an operator sets a bench up"""

    def __init__(self):
        self.hub = subprocess.Popen([*FIFO, str(BUILD / "host" / "tandem_hub"), "--port", "0"],
                                    stdout=subprocess.PIPE, text=True)
        port = re.search(r":(\d+)$", self.hub.stdout.readline().strip()).group(1)
        self.url = f"hub:127.0.0.1:{port}"
        self.fw = subprocess.Popen([*FIFO, str(BUILD / "firmware" / "tandem_fw_float"), "--bus", self.url])
        self.plant_proc = None

    def plant(self, *args):
        self.stop_plant()
        self.plant_proc = subprocess.Popen([str(HIL), "plant", "--bus", self.url, "--quiet", *sets(RIG),
                                            *map(str, args)], stdout=subprocess.PIPE, text=True)

    def stop_plant(self):
        if self.plant_proc:
            self.plant_proc.terminate()
            out = self.plant_proc.communicate(timeout=30)[0]
            assert self.plant_proc.returncode == 0 and "plant on " in out, out
            self.plant_proc = None

    def close(self):
        self.stop_plant()
        for p in (self.fw, self.hub):
            p.terminate()
            p.wait(timeout=10)


@pytest.fixture
def rig():
    r = Rig()
    yield r
    r.close()


def release(rig):
    r = ctl(rig.url, "release")
    assert r.returncode == 0 and r.stdout.strip().endswith("mode IDLE"), (r.stdout, r.stderr)


def test_identify_calibrate_write_then_step_force_shows_the_set_compliance(rig, tmp_path):
    push = ["--push", f"{PUSH}@2.5"]
    sf = ["--set", f"scenario.force={PUSH}", "--set", f"scenario.hold={HOLD}"]
    # on the nominal model the law sets F / (M K_pmd) with the model's springs: the real ones carry
    # sum_i a_i (k_i / k_i,model) of the force it means (a_i its shares), so the payload gives by that much less
    rig.plant(*push)
    p, j = rig_run(tmp_path, rig.url, "step-force", *sf, name="before")
    assert p.returncode == 1 and j["rig"] and not j["passed"], p.stdout + p.stderr
    ratio = 0.5 * RIG["plant.k1"] / K_NOMINAL[0] + 0.5 * RIG["plant.k2"] / K_NOMINAL[1]
    f = j["figures"]
    assert f["steady_deviation_m"] / f["expected_deviation_m"] == pytest.approx(1 / ratio, rel=0.02)
    assert "FAIL  compliance" in p.stdout and j["final_mode"] == "HOLD"
    release(rig)
    # identify on the rig, without a push; its capture is what the calibration reads
    rig.plant()
    capture = tmp_path / "id.log"
    p, j = rig_run(tmp_path, rig.url, "identify", "--capture", capture, name="identify")
    assert p.returncode == 0 and j["passed"] and j["capture"] == str(capture), p.stdout + p.stderr
    release(rig)
    cal = tmp_path / "cal.csv"
    c = subprocess.run([str(CAL), str(capture), "--out", str(cal), "--json", "-", "--quiet"], capture_output=True,
                       text=True, timeout=300)
    assert c.returncode == 0, c.stdout + c.stderr
    fitted = json.loads(c.stdout[c.stdout.index("{"):])["parameters"]
    for k, t in truth_values(base=RIG).items():  # the calibration's own bounds (calib.py)
        assert fitted[k]["value"] == pytest.approx(t, rel=bound(k)), (k, fitted[k], t)
    w = subprocess.run([sys.executable, "-m", "tandem_tools", "params", "write", str(cal), "--bus", rig.url],
                       capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert w.returncode == 0 and "written and read back" in w.stderr, w.stdout + w.stderr
    # calibrated: the set compliance, from the payload sensor and the deflections, within step-force's own
    # matched-model tolerance (check.deviation_rel, 3 %)
    rig.plant(*push)
    p, j = rig_run(tmp_path, rig.url, "step-force", *sf, name="after")
    assert p.returncode == 0 and j["passed"], p.stdout + p.stderr
    f = j["figures"]
    assert f["steady_deviation_m"] == pytest.approx(f["expected_deviation_m"], rel=0.03)
    M = truth_values(base=RIG)["model.M"]
    kpmd = paramcsv.defaults()["ctl.kpmd"]
    assert f["expected_deviation_m"] == pytest.approx(PUSH / (M * kpmd), rel=0.03)  # F / (M K_pmd) on the true M
    release(rig)


def test_a_rig_run_whose_payload_sensor_goes_silent_fails_and_claims_nothing(rig, tmp_path):
    # in the plant's time, from its start: the rig's start-up and grasp take a few seconds on a busy machine,
    # identify's excitation some twenty more
    rig.plant("--set", "fault.sensor_stop_at=8")
    p, j = rig_run(tmp_path, rig.url, "identify")
    assert p.returncode == 1 and not j["passed"], p.stdout + p.stderr
    assert j["figures"] == {} and j["sensors_silent_from_cycle"] is not None
    assert "the payload sensor went silent" in p.stdout and "nothing is claimed" in p.stdout
    # the controller holds on (its own input timeout), and a release sets the payload down
    assert j["final_mode"] == "SAFE_HOLD" and ctl(rig.url, "status").stdout.startswith("mode SAFE_HOLD")
    release(rig)


def test_a_rig_with_no_sync_master_says_so_in_one_line(hub, tmp_path):
    url = f"hub:127.0.0.1:{hub}"
    fw = subprocess.Popen([str(BUILD / "firmware" / "tandem_fw_float"), "--bus", url])
    try:
        p, j = rig_run(tmp_path, url, "grasp")
    finally:
        fw.terminate()
        fw.wait(timeout=10)
    assert p.returncode == 3 and "no SYNC on " + url in p.stdout and "Traceback" not in p.stderr, p.stdout


def test_rig_refuses_what_a_rig_cannot_do_up_front(hub, tmp_path):
    url = f"hub:127.0.0.1:{hub}"
    p, _ = rig_run(tmp_path, url, "drop")
    assert p.returncode == 2 and "only a simulated plant can do" in p.stderr
    p, _ = rig_run(tmp_path, url, "insert")
    assert p.returncode == 2 and "its wall is the simulated plant's" in p.stderr
    p, _ = rig_run(tmp_path, url, "grasp", "--set", "plant.k1=900")
    assert p.returncode == 2 and "the rig's plant is real" in p.stderr
    p, j = rig_run(tmp_path, url, "grasp")  # nobody on the bus
    assert p.returncode == 4 and "no controller on bus" in p.stderr and j["refused"]
    h = subprocess.run([sys.executable, "-m", "tandem_tools", "rig", "run", "--help"], capture_output=True,
                       text=True, timeout=60, cwd=ROOT)
    assert h.returncode == 0 and "--capture FILE.log" in h.stdout and "step-force" in h.stdout
