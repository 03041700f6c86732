"""The calibration's two forms and its validation: the output-error fit
(the model integrated from the motor currents) beside the equation-error
one, on a designed excitation and on a log with nothing designed; what a
log pins only weakly, or without a scale, refused by name; a model checked
on another recording. The truth is the plant's parameters, never read by
the calibration."""
import subprocess

import pytest

from calib import CAL, CLI, HELD_TO, NOMINAL, STIFF_LIGHT, TRUTH, calibrate, sets, truth_values
from conftest import run_hil

FINE = {"plant.substeps": 8}  # as test_calibration.py: the plant's damper lag below the fit's precision


@pytest.fixture(scope="module")
def identify_logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("identify")
    logs = []
    for seed in (1, 2):
        r = run_hil(d, "identify", "--bus", "inproc", "--seed", seed, *sets(TRUTH), *sets(FINE), *sets(NOMINAL),
                    name=f"id{seed}")
        assert r.rc == 0, r.out
        logs.append(r.log)
    return logs


@pytest.fixture(scope="module")
def transport_logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("transport")
    logs = []
    for seed in (1, 2, 3):
        r = run_hil(d, "transport", "--bus", "inproc", "--seed", seed, *sets(TRUTH), *sets(FINE), *sets(NOMINAL),
                    name=f"tr{seed}")
        assert r.report is not None and r.log.exists(), r.out  # fails its tracking on the nominal model, as it should
        logs.append(r.log)
    return logs


# the issue's bounds for a fit from identify, and from a log with nothing designed
IDENTIFY_BOUND = {"k": 0.005, "W": 0.02, "M": 0.02, "c": 0.05, "viscous": 0.05, "coulomb": 0.10}
TRANSPORT_BOUND = {"k": 0.01, "W": 0.03, "M": 0.03}


def test_the_output_error_fit_meets_the_issue_bounds_from_identify_and_its_sigma_covers_the_truth(identify_logs):
    """--method oe: k within 0.5 %, W and M within 2 %, the viscous terms
    within 5 %, Coulomb within 10 %, and the truth inside +-2 sigma for at
    least 90 % of the values (a Gaussian: 95 %)."""
    truth = truth_values()
    inside = total = 0
    for log in identify_logs:
        p, j = calibrate(log, "--method", "oe")
        assert p.returncode == 0, p.stdout + p.stderr
        assert j["method"] == "output error" and j["output_error"]["windows"] > 50, j.get("output_error")
        for k, t in truth.items():
            e = j["parameters"][k]
            assert e["value"] == pytest.approx(t, rel=IDENTIFY_BOUND[k.split(".")[1].rstrip("12")]), (k, e, t)
            inside += abs(e["value"] - t) <= 2 * e["sigma"]
            total += 1
        # its residuals near the sensors' own noise: the deflection sensors' 2 um (and their 1 um steps)
        # within 10 %; the encoders' 2.44 um steps (0.70 um rms where the error is uniform) within 30 %: the
        # fit integrates finer than the plant (32 substeps to its 8), and the carriages' positions show it
        o = j["output_error"]
        assert all(abs(r / (2.44e-6 / 12 ** 0.5) - 1) < 0.3 for r in o["encoder_rms_m"]), o
        assert all(abs(r / (2e-6 ** 2 + 1e-12 / 12) ** 0.5 - 1) < 0.1 for r in o["deflection_rms_m"]), o
    assert inside >= 0.9 * total, (inside, total)


def test_a_transport_log_calibrates_the_masses_and_springs_by_output_error(transport_logs):
    """One move, one way, nothing designed, fitted with --method oe. In
    equation-error form each axis's
    squeeze k_i d_i and its Coulomb term are both constant while it moves, and
    k, M and f_c came out 10 % low at 5 sigma; integrated from the currents,
    the holds before and after the move (friction holding the carriage) pin
    them: the issue's bounds for such a log (k within 1 %, M and W within
    3 %), every one given, and the truth inside +-2 sigma for 90 % of all."""
    truth = truth_values()
    inside = total = 0
    for log in transport_logs:
        p, j = calibrate(log, "--method", "oe")
        assert j["method"] == "output error", j["method"]
        for k, b in (("model.k1", "k"), ("model.k2", "k"), ("model.M", "M"), ("model.W1", "W"), ("model.W2", "W")):
            e = j["parameters"][k]
            assert e["identified"], (k, e)
            assert e["value"] == pytest.approx(truth[k], rel=TRANSPORT_BOUND[b]), (k, e, truth[k])
        for k, t in truth.items():
            e = j["parameters"][k]
            if e["identified"]:
                inside += abs(e["value"] - t) <= 2 * e["sigma"]
                total += 1
            else:
                assert e["why"], (k, e)
    assert inside >= 0.9 * total, (inside, total)


def test_an_output_error_fit_that_follows_no_window_starts_again_from_the_nominal_model(tmp_path):
    """Seed 5's transport log (of 8 tried, the one whose fit did so): from the
    equation-error values the fit settled where every window was 5-28 times
    the sensors' noise off (a fit that follows: 0.6-0.8), dropped two of five
    good windows and left k1 weak. Solved again from the nominal model, the
    model follows all five to the noise and k, M and W meet the bounds."""
    truth = truth_values()
    r = run_hil(tmp_path, "transport", "--bus", "inproc", "--seed", 5, *sets(TRUTH), *sets(FINE), *sets(NOMINAL))
    p, j = calibrate(r.log, "--method", "oe")
    oe = j["output_error"]
    assert oe["restarted_from_nominal"] and oe["windows_dropped"] == 0, oe
    text = subprocess.run([str(CAL), str(r.log), "--method", "oe", "--threads", "1"], capture_output=True, text=True,
                          timeout=600).stdout
    assert "solved again from the nominal model" in text, text
    for k in ("encoder_rms_m", "deflection_rms_m"):
        assert max(oe[k]) < 3e-6, oe  # the sensors' noise: encoder 0.7 um, deflection 2 um (measured)
    for k, b in (("model.k1", "k"), ("model.k2", "k"), ("model.M", "M"), ("model.W1", "W"), ("model.W2", "W")):
        e = j["parameters"][k]
        assert e["identified"] and e["value"] == pytest.approx(truth[k], rel=TRANSPORT_BOUND[b]), (k, e)


def test_in_equation_error_form_a_transport_log_names_what_it_pins_only_together(transport_logs):
    """The default (equation error) on the same logs: the normal matrix's
    weak direction (below 1e-4 of its largest) refuses k, M and the Coulomb
    terms by name rather than printing them 10 % off."""
    for log in transport_logs:
        p, j = calibrate(log)
        assert p.returncode == 1, p.stdout + p.stderr
        assert j["method"] == "equation error" and j["normal_min_eigenvalue"] < 1e-4
        for k in ("model.k1", "model.k2", "model.M", "model.coulomb1", "model.coulomb2"):
            e = j["parameters"][k]
            assert not e["identified"] and e["why"].startswith("weak:") and k in e["why"], (k, e)


def test_an_identify_log_has_no_weak_direction(identify_logs):
    """The designed excitation pins every combination: the normal matrix's
    smallest eigenvalue stays above the weak threshold (1e-4) by some way
    (measured: 9e-4 on a light payload, 0.02 on this testbed)."""
    for log in identify_logs:
        _, j = calibrate(log)
        assert j["normal_min_eigenvalue"] > 5e-4, j["normal_min_eigenvalue"]


def test_a_log_where_only_the_payload_moves_gives_no_masses_or_springs(tmp_path):
    """vibration: the arms hold still, the payload rings. Its equation alone is
    homogeneous in M, k_i, c_i (a fit finds them all 0 with no residual):
    nothing sets the forces' scale, and each is refused by name."""
    r = run_hil(tmp_path, "vibration", "--bus", "inproc", *sets(TRUTH), *sets(NOMINAL))
    p, j = calibrate(r.log)
    assert p.returncode == 1, p.stdout + p.stderr
    for k in ("model.k1", "model.k2", "model.c1", "model.c2", "model.M"):
        e = j["parameters"][k]
        assert not e["identified"] and e["why"].startswith("scale:"), (k, e)


def test_a_model_is_checked_on_another_recording_and_one_30_percent_off_scores_visibly_worse(identify_logs, tmp_path):
    """Validation as system identification does it: the model fitted on one
    identify run, integrated from the currents of another, scores its fit %
    per output (the deflections' 98.7-98.8 %, measured); the same model with
    k1 30 % off, checked on the same recording, scores far worse (measured:
    -75 % and -862 %, worse than holding each window's start). The figures are in
    the table, the JSON and the plot."""
    cal, off = tmp_path / "cal.csv", tmp_path / "off.csv"
    p, j = calibrate(identify_logs[0], "--validate", str(identify_logs[1]), "--out", str(cal))
    assert p.returncode == 0, p.stdout + p.stderr
    v = j["validation"]
    assert v["recording"] == str(identify_logs[1]) and v["windows"] > 50
    good = {k: o["fit_percent"] for k, o in v["outputs"].items()}
    assert min(good["deflection 1"], good["deflection 2"]) > 95 and min(good["encoder 1"], good["encoder 2"]) > 99, good
    assert all(len(o["autocorr"]) == 25 and len(o["xcorr"]) == 51 and o["band"] > 0 for o in v["outputs"].values())
    e = j["parameters"]["model.k1"]
    assert e["ci95"] == pytest.approx(1.96 * e["sigma"])
    assert "fit %" in p.stderr and "deflection 1" in p.stderr  # the table (on stderr beside --json -)
    rows = []
    for line in cal.read_text().splitlines():
        c = line.split(",")
        if c[0] == "model.k1":
            c[2] = str(1.3 * float(c[2]))
        rows.append(",".join(c))
    off.write_text("\n".join(rows) + "\n")
    p, j = calibrate(identify_logs[1], "--init", str(off), "--check")
    assert p.returncode == 0, p.stdout + p.stderr
    bad = {k: o["fit_percent"] for k, o in j["validation"]["outputs"].items()}
    assert bad["deflection 1"] < good["deflection 1"] - 20, (good, bad)
    # and drawn: the CLI's --plot adds the validation's picture
    plots = tmp_path / "plots"
    r = subprocess.run([*CLI, str(identify_logs[0]), "--validate", str(identify_logs[1]), "--plot", str(plots),
                        "--threads", "1"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert (plots / "validation.png").stat().st_size > 10000


def test_a_recording_too_short_to_pin_a_value_says_how_long_and_that_long_pins_every_one(tmp_path):
    """Little damping in stiff springs on a light payload (c1 = 1 N*s/m on
    2500 N/m): 20 s of identify pins c1 only to about +-14 % at 95 %, wider
    than the 5 % a calibration is held to, as sigma over the noise says it
    must. The fit says so and how much more such recording would pin it;
    recorded 1.5 times that long, every value is inside the bounds a
    calibration is held to (k 0.5 %, W and M 2 %, c and b 5 %, f_c 10 %)."""
    short = run_hil(tmp_path, "identify", "--bus", "inproc", *sets(STIFF_LIGHT), name="short")
    assert short.rc == 0, short.out
    p, j = calibrate(short.log)
    assert p.returncode == 0, p.stderr
    longer = j["parameters"]["model.c1"]["record_longer_for_bound"]
    assert longer > 2 and "model.c1: +-" in p.stderr and "would pin it" in p.stderr, p.stderr
    hold = round(1.5 * longer * 20)
    long = run_hil(tmp_path, "identify", "--bus", "inproc", *sets(STIFF_LIGHT), "--set", f"scenario.hold={hold}",
                   name="long")
    assert long.rc == 0, long.out
    p, j = calibrate(long.log)
    assert p.returncode == 0, p.stderr
    for k, t in truth_values(STIFF_LIGHT, base={}).items():
        e = j["parameters"][k]
        assert e["value"] == pytest.approx(t, rel=HELD_TO[k.split(".")[1].rstrip("12")]), (k, e, t)
        assert "record_longer_for_bound" not in e, (k, e)
