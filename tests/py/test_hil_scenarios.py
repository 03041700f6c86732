"""Tier 2 (seconds): every scenario on the default testbed and on two other
parameter sets, in both numeric builds, held against figures computed here
from the theory (design section 4), not from the run."""
import pytest

M = 0.6          # payload + both pads: the mass the law calls M
K1, K2 = 800.0, 1200.0
F_IN = 8.0

# the two other parameter sets the issue asks for
ASYM = ["--set", "plant.k1=500", "--set", "plant.k2=2000", "--set", "ctl.alloc=stiffness"]
POLES = ["--set", "ctl.kpmd=400", "--set", "ctl.kvmd=40", "--set", "ctl.kp1d=22500", "--set", "ctl.kv1d=300",
         "--set", "ctl.kp2d=22500", "--set", "ctl.kv2d=300", "--set", "ctl.f_in=12"]
SETS = {"default": ([], dict(k1=K1, k2=K2, alpha=0.5, kpmd=900.0, f_in=F_IN)),
        "asym-stiffness": (ASYM, dict(k1=500.0, k2=2000.0, alpha=500 / 2500, kpmd=900.0, f_in=F_IN)),
        "poles-squeeze": (POLES, dict(k1=K1, k2=K2, alpha=0.5, kpmd=400.0, f_in=12.0))}
NUMERIC = ["float", "fixed"]


def assert_clean(r):
    assert r.report is not None, r.out
    assert r.report["missed_cycles"] == 0, r.out
    assert r.report["cycles"] > 1000


@pytest.mark.parametrize("numeric", NUMERIC)
@pytest.mark.parametrize("pset", list(SETS))
def test_vibration_settles_as_the_designed_error_system(hil, pset, numeric):
    args, _ = SETS[pset]
    # The arms' initial errors scale with the disturbance (alpha K_pm d / k_i) and
    # shrink with softer payload poles or stiffer springs; their 2 % band must stand
    # above the ~1 um sensor noise, so the other sets disturb by 3 mm, not 1 mm.
    d = 1e-3 if pset == "default" else 3e-3
    r = hil("vibration", "--numeric", numeric, *args, "--set", f"scenario.disturbance={d}")
    assert_clean(r)
    f = r.figures
    assert abs(f["initial_payload_error_m"]) == pytest.approx(d, rel=0.02)
    for meas, exp in (("payload_settle_s", "expected_payload_settle_s"), ("arm_settle_s", "expected_arm_settle_s")):
        assert f[meas] == pytest.approx(f[exp], rel=0.15), (meas, f)
    # the arms are set faster than the payload (thesis: the arm errors die first)
    assert f["arm_settle_s"] < 0.5 * f["payload_settle_s"]
    assert r.rc == 0, r.out


@pytest.mark.parametrize("numeric", NUMERIC)
@pytest.mark.parametrize("pset", list(SETS))
def test_step_force_gives_the_set_compliance_without_being_told(hil, pset, numeric):
    args, p = SETS[pset]
    F = 2.0
    r = hil("step-force", "--numeric", numeric, *args)
    assert_clean(r)
    f = r.figures
    # the steady deviation is F / (M K_pmd); the controller never hears of F
    assert f["steady_deviation_m"] == pytest.approx(F / (M * p["kpmd"]), rel=0.03)
    # the arms then carry -F by the feedback share on top of the squeeze
    a = p["alpha"]
    d1, d2 = f["spring_deflection_m"]
    assert d1 == pytest.approx((p["f_in"] - a * F) / p["k1"], rel=0.03)
    assert d2 == pytest.approx(-(p["f_in"] + (1 - a) * F) / p["k2"], rel=0.03)
    assert r.rc == 0, r.out


@pytest.mark.parametrize("numeric", NUMERIC)
@pytest.mark.parametrize("pset", list(SETS))
def test_transport_tracks_within_0_2_mm_with_steady_squeeze(hil, pset, numeric):
    args, p = SETS[pset]
    r = hil("transport", "--numeric", numeric, *args)
    assert_clean(r)
    f = r.figures
    assert f["max_tracking_error_m"] <= 0.2e-3
    assert f["internal_force_max_dev_n"] <= 0.10 * p["f_in"]
    assert f["final_position_m"] == pytest.approx(0.1, abs=0.2e-3)
    assert not r.report["payload_dropped"]
    assert r.rc == 0, r.out


@pytest.mark.parametrize("numeric", NUMERIC)
def test_disturbed_transport_settles_then_tracks(hil, numeric):
    r = hil("disturbed-transport", "--numeric", numeric)
    assert_clean(r)
    f = r.figures
    assert f["payload_settle_s"] == pytest.approx(f["expected_payload_settle_s"], rel=0.15)
    assert f["max_tracking_error_m"] <= 0.2e-3
    assert r.rc == 0, r.out


@pytest.mark.parametrize("numeric", NUMERIC)
def test_insert_presses_with_the_force_of_the_set_compliance(hil, numeric):
    r = hil("insert", "--numeric", numeric)
    assert_clean(r)
    f = r.figures
    kpm, kw = M * 900.0, 1e5
    contact = 0.15 - 0.02
    assert f["contact_m"] == pytest.approx(contact)
    expected = kpm * (f["target_m"] - contact) / (1 + kpm / kw)
    assert expected == pytest.approx(2.0, rel=0.01)  # the scenario aims at 2 N
    assert f["contact_force_n"] == pytest.approx(expected, rel=0.10)
    assert r.rc == 0, r.out


@pytest.mark.parametrize("numeric", NUMERIC)
def test_grasp_closes_ramps_and_holds_the_squeeze(hil, numeric):
    r = hil("grasp", "--numeric", numeric)
    assert_clean(r)
    f = r.figures
    assert f["internal_force_n"] == pytest.approx(F_IN, rel=0.02)
    assert abs(f["payload_creep_m"]) < 1e-4
    # friction must carry the weight: the squeeze is above M_payload g / (2 mu)
    assert r.report["min_pad_force_n"] > 0.5 * 9.81 / (2 * 0.6)
    assert r.rc == 0, r.out


@pytest.mark.parametrize("numeric", NUMERIC)
def test_drop_is_detected_and_reported(hil, numeric):
    r = hil("drop", "--numeric", numeric)
    assert_clean(r)
    assert r.report["payload_dropped"]
    assert r.figures["drop_detected"]
    assert r.report["final_mode"] == "FAULT"
    assert "lost grasp" in r.out or "payload lost" in r.out
    assert r.rc == 0, r.out


@pytest.mark.parametrize("scenario", ["grasp", "vibration", "transport", "disturbed-transport", "step-force",
                                      "insert", "drop"])
def test_fixed_point_outputs_stay_within_half_a_percent_of_float(hil, tmp_path, scenario):
    """The float run's controller inputs, replayed into the fixed-point build
    (both integrating the currents really applied), give commands within 0.5 %
    of full scale (the 5 A current limit) in every cycle."""
    import json
    import subprocess
    from conftest import HIL
    r = hil(scenario, "--bus", "inproc")
    assert r.report is not None, r.out
    out = tmp_path / "replay.json"
    p = subprocess.run([str(HIL), "replay", str(r.log), "--numeric", "fixed", "--json", str(out)],
                       capture_output=True, text=True, timeout=120)
    rep = json.loads(out.read_text())
    assert rep["cycles"] == r.report["cycles"]
    assert rep["unmatched"] == 0
    assert rep["max_current_diff_pct_fs"] <= 0.5, p.stdout
    assert p.returncode == 0, p.stdout + p.stderr
