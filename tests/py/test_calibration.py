"""Calibration on Ceres: from what a bench records (the bus traffic), the
model the controller runs on. The truth a test holds the fit against is the
plant's parameters, which the calibration never reads."""
import json
import subprocess

import pytest

from calib import CAL, CLI, NOMINAL, STIFF_LIGHT, TRUTH, bound, calibrate, identify_and_calibrate, sets, truth_values
from conftest import run_hil

# The plant's springs damp with the velocity at the start of each physics
# substep (semi-implicit Euler): their damper lags half a substep, which the
# payload's equation sees as c h / 2 of mass per spring (0.07 % of M at the
# default 2 substeps, three times the fit's 1 sigma). Finer substeps put that
# below the fit's precision, so that the truth is the continuous model's.
FINE = {"plant.substeps": 8}


@pytest.fixture(scope="module")
def identify_logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("identify")
    logs = []
    for seed in range(1, 6):
        r = run_hil(d, "identify", "--bus", "inproc", "--seed", seed, *sets(TRUTH), *sets(FINE), *sets(NOMINAL),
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
    assert p.returncode == 1, p.stdout + p.stderr  # done, and the verdict is no (host/tandem_exit.h)
    for k, e in j["parameters"].items():
        assert not e["identified"] and "value" not in e and e["why"], (k, e)
    assert "identify" in p.stdout + p.stderr  # it says how to record what it needs (the table goes to stderr with --json -)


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
    # an event whose length field says 2 GiB (liblcm itself would crash on it), and one cut in half
    badlen = bytearray(log.read_bytes())
    badlen[24:28] = b"\x7f\xff\xff\xff"
    (tmp_path / "badlen.lcm").write_bytes(bytes(badlen))
    whole = log.read_bytes()
    cut = whole.index(b"\xed\xa1\xda\x01", len(whole) // 2) + 40  # inside an event's data (LCM's sync word)
    (tmp_path / "half.lcm").write_bytes(whole[:cut])
    (tmp_path / "adir").mkdir()
    for path, words in ((empty, "empty"), (corrupt, "control cycles only"), (text, "no CAN frames"),
                        (report, "no CAN frames"), (cap, "SENSORS"), (tmp_path / "missing.lcm", "cannot read"),
                        (tmp_path / "adir", "is a directory")):
        p, _ = calibrate(path)
        assert p.returncode == 2, (path, p.returncode, p.stderr)
        assert words in p.stderr, (path, p.stderr)
    # a log cut in half still calibrates from what it holds, and says where it was cut; so does one whose
    # first event's length is damaged (read on from the next event: host/lcm_read.cpp); both end in exit 2
    # with the damage on the last line, after the table and the files
    for name, words in (("half.lcm", "nothing readable after it"),
                        ("badlen.lcm", "at byte 0: an event of 2147483647 data bytes")):
        out = tmp_path / (name + ".csv")
        p = subprocess.run([str(CAL), str(tmp_path / name), "--out", str(out)], capture_output=True, text=True,
                           timeout=300)
        last = p.stderr.strip().splitlines()[-1]
        assert p.returncode == 2 and "is damaged" in last and words in last, (name, p.returncode, p.stderr)
        assert "model.M " in p.stdout and "model.M," in out.read_text(), (name, p.stdout)
    # nominal values outside params.csv's range (an --init row; the same check covers the log's TANDEM_PARAMS):
    # a zero force per ampere once "identified" every parameter at 1e-19 with exit 0
    for row, rng in (("model.force_per_amp,N/A,0", "[0.01, 10000]"), ("model.M,kg,-1", "[0.01, 50]")):
        init = tmp_path / "init.csv"
        init.write_text("name,unit,value\n" + row + "\n")
        p, _ = calibrate(log, "--init", init)
        assert p.returncode == 2 and "outside params.csv's range " + rng in p.stderr, (row, p.stderr)
        assert "nothing was fitted" in p.stderr and "calibrated" not in p.stdout
    # outputs that cannot be written are errors, never "wrote"
    for opt in ("--out", "--json", "--series"):
        p, _ = calibrate(log, opt, "/dev/full")
        assert p.returncode == 2 and "cannot write '/dev/full'" in p.stderr, (opt, p.stderr)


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
    p = subprocess.run([*CLI, str(asc), "--json", "-", "--plot", str(tmp_path / "plots")], capture_output=True,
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
    cal = tmp_path_factory.mktemp("round") / "cal.csv"
    identify_and_calibrate(cal.parent, ROUND, "--out", str(cal))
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


def test_a_long_identify_run_keeps_its_squeeze_around_the_set_one_and_the_payload(tmp_path):
    """60 s of excitation (three periods of squeeze changes up by 25 % and
    back): the pads' normal force returns to the set squeeze after each
    period, it does not drift (it once shrank 4 % a period until the payload
    slipped out), and it never goes below the set squeeze."""
    import numpy as np
    from tandem_tools import lcmlog
    r = run_hil(tmp_path, "identify", "--bus", "inproc", "--set", "scenario.hold=60", *sets(TRUTH), *sets(NOMINAL))
    assert r.rc == 0, r.out
    assert not r.report["payload_dropped"]
    msgs, _ = lcmlog.read(r.log)
    n = np.array([(s.cycle, s.n1) for s in msgs["TANDEM_TRUTH"]])
    medians = [np.median(n[(n[:, 0] >= w) & (n[:, 0] < w + 5000), 1]) for w in range(5000, 60000, 5000)]
    # the squeeze the law holds on the nominal model (not 8 N: its k is off), the same in every window
    assert max(medians) / min(medians) < 1.02, medians
    assert min(n[n[:, 0] > 5000, 1]) > 0.85 * min(medians)  # the fast moves take some (inertia), not the squeeze
    assert max(n[:, 1]) > 1.2 * max(medians)  # and it did go up


def test_a_stiff_light_testbed_calibrates_within_the_bounds_too(tmp_path):
    """Stiff springs on a light payload (k 2500/4000 N/m, 0.15 kg: the payload's
    own mode near 26 Hz) with other gains and squeeze. Its viscous coefficients
    once came out 12 % low on target steps of 1 mm (the excitation too small
    against the deflection sensor's noise); identify now steps as far as the
    springs' and currents' headroom allows."""
    bed = STIFF_LIGHT
    r = run_hil(tmp_path, "identify", "--bus", "inproc", *sets(bed))
    assert r.rc == 0, r.out
    assert r.report["derived"]  # the steps' size was derived, and said so
    p, j = calibrate(r.log)
    assert p.returncode == 0, p.stdout + p.stderr
    for k, t in truth_values(bed, base={}).items():
        assert j["parameters"][k]["value"] == pytest.approx(t, rel=bound(k)), (k, j["parameters"][k], t)


def test_the_readme_flow_on_the_nominal_model_then_calibrated(tmp_path):
    """README's flow: --model nominal keeps the controller on params.csv's
    nominal model while the plant is off it; the wrapper's calibration brings
    step-force back to F / (M K_pmd)."""
    bed = ["--set", "plant.k1=1000", "--set", "plant.k2=900", "--set", "plant.c1=2.6", "--set", "plant.payload_mass=0.65"]
    r = run_hil(tmp_path, "identify", "--bus", "inproc", "--model", "nominal", *bed)
    assert r.rc == 0, r.out
    cal = tmp_path / "cal.csv"
    p = subprocess.run([*CLI, str(r.log), "--out", str(cal), "--json", "-"], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    j = json.loads(p.stdout)
    assert j["parameters"]["model.k1"]["nominal"] == 800  # the nominal model, not the truth
    miss = run_hil(tmp_path, "step-force", "--bus", "inproc", "--model", "nominal", *bed, name="nominal")
    back = run_hil(tmp_path, "step-force", "--bus", "inproc", "--params", str(cal), *bed, name="calibrated")
    assert miss.rc == 1 and back.rc == 0, (miss.out, back.out)
    f = back.figures
    assert f["steady_deviation_m"] == pytest.approx(f["expected_deviation_m"], rel=0.01)
    # a plot directory that cannot be made is said before the fit writes --out
    bad = subprocess.run([*CLI, str(r.log), "--out", str(tmp_path / "c2.csv"), "--plot", "/dev/null/p"],
                         capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "cannot write plots" in bad.stderr and not (tmp_path / "c2.csv").exists()


def identify_on_nominal_and_fit(tmp_path, bed):
    """identify on testbed `bed` under the nominal model, then the fit, which
    must give every parameter (exit 0); its JSON"""
    return identify_and_calibrate(tmp_path, bed)[1]


def test_a_light_payload_on_the_nominal_model_gives_both_springs_though_they_correlate(tmp_path):
    """A 0.12 kg payload (M 0.22 kg) under a controller that thinks 0.6 kg: the
    springs' forces on it nearly cancel, so its equation fixes k1/k2 sharply and
    the arms' equations their common scale; k1 and k2 correlate at 0.998, yet
    each is known to well under 0.1 % (the noise's share of its sigma). They were once refused for that
    correlation alone; the marginal 1 sigma is what decides."""
    bed = dict(TRUTH, **{"plant.payload_mass": 0.12})
    j = identify_on_nominal_and_fit(tmp_path, bed)
    for k, t in truth_values(base=bed).items():
        assert j["parameters"][k]["value"] == pytest.approx(t, rel=bound(k)), (k, j["parameters"][k], t)
    for k in ("model.k1", "model.k2"):  # the noise's share of sigma, beside the 0.1 % model error added to it
        e = j["parameters"][k]
        assert (e["sigma"] ** 2 - (0.001 * e["value"]) ** 2) ** 0.5 < 0.001 * e["value"], e
    assert abs(j["correlation"]["model.k1"]["model.k2"]) > 0.99


def test_a_rail_without_viscous_friction_gives_it_near_zero_not_a_refusal(tmp_path):
    """plant.viscous = 0 under a nominal model of 2 N*s/m: the data pin b_i at
    zero to a small share of the nominal; that is a value (within 3 sigma of 0,
    never negative), and the rest still within the issue's bounds."""
    bed = dict(TRUTH, **{"plant.viscous": 0.0})
    j = identify_on_nominal_and_fit(tmp_path, bed)
    for k, t in truth_values(base=bed).items():
        e = j["parameters"][k]
        if k.startswith("model.viscous"):
            assert 0 <= e["value"] < 3 * e["sigma"] and e["sigma"] < 0.05 * e["nominal"], (k, e)
        else:
            assert e["value"] == pytest.approx(t, rel=bound(k)), (k, e, t)


def test_soft_springs_identify_moves_no_faster_than_the_grasp_allows_and_calibrate(tmp_path):
    """Springs of 500/600 N/m: identify's fastest move at the default 0.45 s
    needed more deflection than the springs have, and the controller's
    pre-flight refused it 19.5 s into the run. The fastest move is now derived
    from the grasp's reserve (slower here), every command is accepted, the
    fastest move runs inside the hold, and the fit is inside the issue's
    bounds."""
    bed = {"plant.k1": 500, "plant.k2": 600}
    r = run_hil(tmp_path, "identify", "--bus", "inproc", *sets(bed))
    assert r.rc == 0, r.out
    fast = [float(line.split("=")[1].split(":")[0]) for line in r.report["derived"]
            if line.startswith("scenario.move_fast")]
    assert fast and 0.45 < fast[0] <= 1.2, r.report["derived"]
    # the fastest move ran inside the hold: its line at 40 mm / (0.75 move_fast) (ctl_traj.h)
    assert r.figures["arm_speed_max_m_s"] > 0.95 * 0.04 / (0.75 * fast[0]), (r.figures, fast)
    p, j = calibrate(r.log)
    assert p.returncode == 0, p.stdout + p.stderr
    for k, t in truth_values(bed, base={}).items():
        assert j["parameters"][k]["value"] == pytest.approx(t, rel=bound(k)), (k, j["parameters"][k], t)


def test_springs_too_soft_for_moves_at_two_speeds_refuse_identify_up_front(tmp_path):
    """k1 = 471 N/m: half of the grasp's reserve takes the payload's inertia on
    40 mm moves no faster than in about 6 s, and identify needs two speeds
    within 1.2 s: refused with that reason before the excitation, payload held."""
    r = run_hil(tmp_path, "identify", "--bus", "inproc", "--set", "plant.k1=471")
    assert r.rc == 4 and r.report["refused"], r.out
    assert "grasp's reserve" in r.out and "two speeds" in r.out, r.out
    assert not r.report["payload_dropped"], r.report


def candump_losing(log, out, lose, seed=11):
    """the log's bus traffic as a candump -l capture that lost frames: lose(frame id, random) says which"""
    import random
    from tandem_tools import lcmlog
    r = random.Random(seed)
    msgs, _ = lcmlog.read(log)
    dropped = 0
    with open(out, "w") as f:
        for fr in msgs["TANDEM_CAN"]:
            if lose(fr.id, r):
                dropped += fr.id == 0x080
                continue
            f.write("(%.6f) can0 %03X#%s\n" % (1.7e9 + fr.utime * 1e-6, fr.id, bytes(fr.data[:fr.dlc]).hex().upper()))
    return dropped


@pytest.mark.parametrize("share", [0.005, 0.02])
def test_a_capture_that_lost_sync_frames_fits_as_the_whole_one_and_says_what_it_lost(identify_logs, tmp_path, share):
    # a lost SYNC merged two cycles, and the masses came out 14-20 % low at 0.5 % lost, with exit 0: each
    # cycle is now found by its counter and rebuilt from the frames that name it
    cap = tmp_path / "lost.log"
    n = candump_losing(identify_logs[0], cap, lambda fid, r: fid == 0x080 and r.random() < share)
    assert n > 50
    p, j = calibrate(cap)
    assert p.returncode == 0, p.stderr
    assert f"the recording lost {n} SYNC frames" in p.stderr and j["continuity"]["syncs_lost"] == n
    for k, t in truth_values().items():
        assert j["parameters"][k]["value"] == pytest.approx(t, rel=bound(k)), (k, j["parameters"][k], t)


def test_a_capture_that_lost_whole_cycles_leaves_them_out_and_still_fits(identify_logs, tmp_path):
    # a capture that dropped stretches of the bus (every frame of a cycle): those cycles are left empty, the
    # samples around them unused
    import random
    cap, gone = tmp_path / "gaps.log", set()
    r = random.Random(5)
    from tandem_tools import lcmlog
    msgs, _ = lcmlog.read(identify_logs[0])
    cycle = -1
    with open(cap, "w") as f:
        for fr in msgs["TANDEM_CAN"]:
            if fr.id == 0x080:
                cycle += 1
                if r.random() < 0.0005:
                    gone.add(cycle)
            if cycle in gone:
                continue
            f.write("(%.6f) can0 %03X#%s\n" % (1.7e9 + fr.utime * 1e-6, fr.id, bytes(fr.data[:fr.dlc]).hex().upper()))
    assert len(gone) >= 5
    p, j = calibrate(cap)
    assert p.returncode == 0, p.stderr
    assert j["continuity"]["cycles_lost_whole"] == len(gone), j["continuity"]
    for k, t in truth_values().items():
        assert j["parameters"][k]["value"] == pytest.approx(t, rel=bound(k)), (k, j["parameters"][k], t)
