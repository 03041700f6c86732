"""Calibration on Ceres: from what a bench records (the bus traffic), the
model the controller runs on. The truth a test holds the fit against is the
plant's parameters, which the calibration never reads."""
import json
import math
import subprocess

import pytest

from conftest import BUILD, ROOT, run_hil

CAL = BUILD / "calibration" / "tandem_calibrate"
CLI = [str(ROOT / ".venv" / "bin" / "python"), str(ROOT / "tools" / "calibrate_cli.py")]

# the testbed as it really is, 10-40 % off params.csv's nominal values ...
TRUTH = {"plant.k1": 1000, "plant.k2": 900, "plant.c1": 2.6, "plant.c2": 1.4, "plant.carriage_mass": 1.12,
         "plant.viscous": 2.6, "plant.coulomb": 1.1, "plant.payload_mass": 0.65}
# ... and the controller on the nominal model (model.* follows plant.* unless set)
NOMINAL = {"model.k1": 800, "model.k2": 1200, "model.c1": 2, "model.c2": 2, "model.W1": 4.7479, "model.W2": 4.7479,
           "model.viscous1": 2, "model.viscous2": 2, "model.coulomb1": 1.5, "model.coulomb2": 1.5, "model.M": 0.6,
           "model.m_payload": 0.5}


def sets(d):
    return [a for k, v in d.items() for a in ("--set", f"{k}={v}")]


def truth_values(p=None):
    """What each fitted parameter really is on the TRUTH testbed (from plant.*):
    W = m_c + J / r^2, r = lead / 2 pi; M = payload + both pads."""
    from theory import DBC  # noqa: F401  (the schema's defaults come with params.csv)
    defaults = {}
    import csv
    with open(ROOT / "firmware" / "params" / "params.csv") as f:
        for row in csv.DictReader(line for line in f if not line.startswith("#")):
            defaults[row["name"]] = float(row["default"])
    q = dict(defaults, **TRUTH, **(p or {}))
    r = q["plant.lead"] / (2 * math.pi)
    W = q["plant.carriage_mass"] + q["plant.rotor_inertia"] / r ** 2
    return {"model.W1": W, "model.W2": W, "model.k1": q["plant.k1"], "model.k2": q["plant.k2"],
            "model.c1": q["plant.c1"], "model.c2": q["plant.c2"], "model.viscous1": q["plant.viscous"],
            "model.viscous2": q["plant.viscous"], "model.coulomb1": q["plant.coulomb"],
            "model.coulomb2": q["plant.coulomb"], "model.M": q["plant.payload_mass"] + 2 * q["plant.pad_mass"]}


# the bounds on each parameter's error
BOUND = {"k": 0.01, "W": 0.03, "M": 0.03, "c": 0.10, "viscous": 0.10, "coulomb": 0.15}


def bound(key):
    name = key.split(".")[1].rstrip("12")
    return BOUND[name]


def calibrate(path, *args):
    p = subprocess.run([str(CAL), str(path), "--json", "-", "--quiet", *args], capture_output=True, text=True,
                       timeout=300)
    j = json.loads(p.stdout[p.stdout.index("{"):]) if "{" in p.stdout else None
    return p, j


@pytest.fixture(scope="module")
def identify_logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("identify")
    logs = []
    for seed in range(1, 6):
        r = run_hil(d, "identify", "--bus", "inproc", "--seed", seed, *sets(TRUTH), *sets(NOMINAL),
                    name=f"id{seed}")
        assert r.rc == 0, r.out
        logs.append(r.log)
    return logs


def test_the_fit_recovers_a_testbed_off_nominal_and_its_2_sigma_covers_the_truth(identify_logs):
    truth = truth_values()
    inside = {k: 0 for k in truth}
    for log in identify_logs:
        p, j = calibrate(log)
        assert p.returncode == 0, p.stdout + p.stderr
        for k, t in truth.items():
            e = j["parameters"][k]
            assert e["identified"], (k, e)
            # within the bound of the truth, off a nominal 10-40 % away
            assert e["value"] == pytest.approx(t, rel=bound(k)), (k, e["value"], t)
            assert abs(e["nominal"] / t - 1) > 0.05 or k.startswith("model.W"), k
            inside[k] += abs(e["value"] - t) <= 2 * e["sigma"]
    # the reported 1 sigma is honest: the truth inside +-2 sigma for 4 seeds of 5 at least
    assert all(n >= 4 for n in inside.values()), inside


def test_the_written_file_is_a_parameter_file_the_hil_loads(identify_logs, tmp_path):
    out = tmp_path / "cal.csv"
    p, _ = calibrate(identify_logs[0], "--out", str(out))
    assert p.returncode == 0
    rows = [l.split(",") for l in out.read_text().splitlines() if l and not l.startswith(("#", "name,"))]
    assert sorted(r[0] for r in rows) == sorted(truth_values())
    # and the HIL takes it (the controller's keys only)
    r = run_hil(tmp_path, "grasp", "--bus", "inproc", "--params", str(out), *sets(TRUTH))
    assert r.rc == 0, r.out


def test_a_grasp_only_log_names_what_it_cannot_identify_and_gives_no_values(tmp_path):
    r = run_hil(tmp_path, "grasp", "--bus", "inproc")
    p, j = calibrate(r.log)
    assert p.returncode == 3, p.stdout + p.stderr
    for k, e in j["parameters"].items():
        assert not e["identified"] and "value" not in e and e["why"], (k, e)
    assert "identify" in p.stdout  # it says how to record what it needs


def test_bad_recordings_are_refused_with_a_message_and_no_crash(tmp_path, identify_logs):
    log = identify_logs[0]
    empty = tmp_path / "empty.lcm"
    empty.write_bytes(b"")
    corrupt = tmp_path / "corrupt.lcm"
    corrupt.write_bytes(log.read_bytes()[:5000] + b"\x00" * 64)
    text = tmp_path / "notes.txt"
    text.write_text("a log of another kind\n" * 50)
    report = tmp_path / "report.json"
    report.write_text(json.dumps({"figures": {}}))
    # a capture lacking the sensor node's frames
    cap = tmp_path / "nosensors.log"
    from tandem_tools import lcmlog
    msgs, _ = lcmlog.read(log)
    with open(cap, "w") as f:
        for fr in msgs["TANDEM_CAN"]:
            if fr.id != 0x190:
                f.write(f"({fr.utime * 1e-6:.6f}) can0 {fr.id:03X}#{bytes(fr.data[:fr.dlc]).hex().upper()}\n")
    for path, words in ((empty, "empty"), (corrupt, "control cycles only"), (text, "no CAN frames"),
                        (report, "no CAN frames"), (cap, "SENSORS"), (tmp_path / "missing.lcm", "cannot read")):
        p, _ = calibrate(path)
        assert p.returncode == 2, (path, p.returncode, p.stderr)
        assert words in p.stderr, (path, p.stderr)


def test_a_vector_asc_capture_calibrates_like_the_log_it_was_taken_from(identify_logs, tmp_path):
    """python-can captures other than candump's format are converted first (.asc here)."""
    import can
    from tandem_tools import lcmlog
    msgs, _ = lcmlog.read(identify_logs[1])
    asc = tmp_path / "capture.asc"
    with can.ASCWriter(str(asc)) as w:
        for fr in msgs["TANDEM_CAN"]:
            w.on_message_received(can.Message(timestamp=fr.utime * 1e-6, arbitration_id=fr.id, is_extended_id=False,
                                              data=bytes(fr.data[:fr.dlc])))
    out = tmp_path / "r.json"
    p = subprocess.run([*CLI, str(asc), "--json", "--plot", str(tmp_path / "plots")], capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    j = json.loads(p.stdout)
    for k, t in truth_values().items():
        assert j["parameters"][k]["value"] == pytest.approx(t, rel=bound(k)), k
    assert (tmp_path / "plots" / "calibration.png").stat().st_size > 10000
    assert not out.exists()


# the round trip on a payload 48 % heavier than nominal (M 40 % off: 0.84 for 0.6 kg), where
# all three scenarios miss the theory on the nominal model
ROUND = dict(TRUTH, **{"plant.payload_mass": 0.74})


@pytest.fixture(scope="module")
def round_trip_model(tmp_path_factory):
    d = tmp_path_factory.mktemp("round")
    r = run_hil(d, "identify", "--bus", "inproc", *sets(ROUND), *sets(NOMINAL))
    assert r.rc == 0, r.out
    cal = d / "cal.csv"
    p, _ = calibrate(r.log, "--out", str(cal))
    assert p.returncode == 0, p.stdout + p.stderr
    return cal


@pytest.mark.parametrize("scenario", ["vibration", "step-force", "transport"])
def test_a_calibrated_model_brings_a_scenario_back_to_the_theory(round_trip_model, tmp_path, scenario):
    """On the truth off nominal, the nominal model misses the theory; the file
    calibrated from the identify log brings it back within the tolerances of a
    matched model."""
    miss = run_hil(tmp_path, scenario, "--bus", "inproc", *sets(ROUND), *sets(NOMINAL), name="nominal")
    back = run_hil(tmp_path, scenario, "--bus", "inproc", "--params", str(round_trip_model), *sets(ROUND),
                   name="calibrated")
    assert miss.rc == 1, miss.out       # out of tolerance on the nominal model
    assert back.rc == 0, back.out       # within them on the calibrated one
    f0, f1 = miss.figures, back.figures
    if scenario == "step-force":
        # F / (M K_pmd) with the true M; the nominal M (0.6 for 0.84 kg) presses 40 % too far
        assert f0["steady_deviation_m"] / f0["expected_deviation_m"] == pytest.approx(0.84 / 0.6, rel=0.03)
        assert f1["steady_deviation_m"] / f1["expected_deviation_m"] == pytest.approx(1, rel=0.03)
    elif scenario == "transport":
        assert f0["max_tracking_error_m"] > 2e-4 > f1["max_tracking_error_m"]
    else:
        # the arms' error system is off its designed poles by more than the 20 % band
        assert abs(f0["arm_settle_s"] / f0["expected_arm_settle_s"] - 1) > 0.2
        assert abs(f1["arm_settle_s"] / f1["expected_arm_settle_s"] - 1) <= 0.2
