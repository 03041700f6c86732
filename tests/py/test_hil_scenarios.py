"""Tier 2 (seconds): every scenario on the default testbed and on two other
parameter sets, in both numeric builds. Each judged figure is held against its
expected value computed here (theory.py: numpy/scipy from the parameters and
the plant's truth in the run's log), with the tolerance of the scenario's .scn
file; the HIL's own measurement is recomputed here from the truth too."""
import numpy as np
import pytest

import theory
from theory import PERIOD, RunLog, scenario_checks

# the two other parameter sets besides the defaults
ASYM = ["--set", "plant.k1=500", "--set", "plant.k2=2000", "--set", "ctl.alloc=stiffness"]
POLES = ["--set", "ctl.kpmd=400", "--set", "ctl.kvmd=40", "--set", "ctl.kp1d=22500", "--set", "ctl.kv1d=300",
         "--set", "ctl.kp2d=22500", "--set", "ctl.kv2d=300", "--set", "ctl.f_in=12"]
SETS = {"default": [], "asym-stiffness": ASYM, "poles-squeeze": POLES}
NUMERIC = ["float", "fixed"]


def assert_clean(r):
    assert r.report is not None, r.out
    assert r.report["missed_cycles"] == 0, r.out
    assert r.report["cycles"] > 1000
    assert not r.report["refusals"], r.report["refusals"]


def payload_target(log, first):
    """The commanded target from sample `first` on: the rest position plus
    every STEP and MOVE the controller accepted, from the cycle of its reply
    (eq. 3-42 moves), with its rate and acceleration (the moves' own, by
    central differences of the formulas)."""
    p = log.p
    n = len(log.truth["x_m"])
    k = np.arange(n)
    x, v, a = np.full(n, log.rest_position(first)), np.zeros(n), np.zeros(n)
    h = 1e-5
    for cycle, op, d in log.accepted:
        value = d["mantissa"] * 10.0 ** d["exp10"]
        if op == "STEP":
            x[k >= cycle] += value
        elif op in ("MOVE", "INSERT"):
            t = (k + 1 - cycle) * PERIOD
            m = lambda tt: theory.move(tt, value, p["ctl.move_duration"], p["ctl.move_transition"])
            x += m(t)
            v += (m(t + h) - m(t - h)) / (2 * h)
            a += (m(t + h) - 2 * m(t) + m(t - h)) / (h * h)
    return x, v, a


def settling_figures(log, first, n, width):
    """Measured (truth) and designed settling of the payload and the arms over
    n samples from `first`: at 2 % of the peak (the thesis's measure), and the
    filtered measured and designed errors for other bands."""
    p = log.p
    x_md, v_md, a_md = (v[first:first + n] for v in payload_target(log, first - 1))
    tr = {key: v[first:first + n] for key, v in log.truth.items()}
    em = x_md - tr["x_m"]
    e1, e2 = theory.arm_errors(p, tr, x_md, v_md, a_md, p["ctl.f_in"])
    d = lambda e: (-3 * e[0] + 4 * e[1] - e[2]) / (2 * PERIOD)  # one-sided: the errors jump at the action
    x0 = [em[0], v_md[0] - tr["v_m"][0], e1[0], d(e1), e2[0], d(e2)]
    des = theory.designed_linear(x0, n, theory.true_M(p), p["ctl.kpmd"], p["ctl.kvmd"], (p["ctl.kp1d"], p["ctl.kp2d"]),
                                 (p["ctl.kv1d"], p["ctl.kv2d"]), (p["plant.k1"], p["plant.k2"]))
    sm = lambda v: theory.smooth(v, width)
    st = lambda v: theory.settling_time(sm(v), tail=50)
    return dict(payload=st(em), arms=max(st(e1), st(e2)), exp_payload=st(des[:, 0]),
                exp_arms=max(st(des[:, 2]), st(des[:, 4])), e0=em[0],
                peak_payload=np.abs(sm(em)).max(), des_payload=sm(des[:, 0]), des_arms=(sm(des[:, 2]), sm(des[:, 4])))


def assert_the_hil_band_and_design(f, s):
    """The HIL's settling band is 2 % of the peak or wider (noise, residual),
    as it says; its designed time for that band is the design's, computed here."""
    band = f["payload_settle_band_m"]
    assert band >= 0.02 * s["peak_payload"] * 0.99  # the HIL takes the peak about the final value
    if not (f["payload_settle_band_by_noise"] or f["payload_settle_band_by_residual"]):
        assert band == pytest.approx(0.02 * s["peak_payload"], rel=0.01)
    assert f["expected_payload_settle_s"] == pytest.approx(theory.settling_time_abs(s["des_payload"], band), abs=1.5e-3)


@pytest.mark.parametrize("numeric", NUMERIC)
@pytest.mark.parametrize("pset", list(SETS))
def test_vibration_settles_as_the_designed_error_system(hil, pset, numeric):
    # The arms' initial errors scale with the disturbance (alpha K_pm d / k_i) and
    # shrink with softer payload poles or stiffer springs; their 2 % band must stand
    # above the ~1 um sensor noise, so the other sets disturb by 3 mm, not 1 mm.
    d = 1e-3 if pset == "default" else 3e-3
    r = hil("vibration", "--numeric", numeric, *SETS[pset], "--set", f"scenario.disturbance={d}")
    assert_clean(r)
    c = scenario_checks("vibration")
    log = RunLog(r.log)
    first = log.command_cycle("STEP") + 1
    s = settling_figures(log, first, len(log.truth["x_m"]) - first, int(c["settle_filter_samples"]))
    f = r.figures
    assert s["e0"] == pytest.approx(-d, rel=0.02)
    # the HIL's band and design are the ones computed here from its truth
    assert_the_hil_band_and_design(f, s)
    # and at 2 % of the peak (the thesis's measure) the errors settle as the
    # designed system does
    assert s["payload"] == pytest.approx(s["exp_payload"], rel=c["settle_rel"])
    assert s["arms"] == pytest.approx(s["exp_arms"], rel=c["settle_rel"])
    # the arms are set faster than the payload (thesis: the arm errors die first)
    assert s["arms"] < 0.5 * s["payload"]
    assert r.rc == 0, r.out


@pytest.mark.parametrize("numeric", NUMERIC)
@pytest.mark.parametrize("pset", list(SETS))
def test_step_force_gives_the_set_compliance_without_being_told(hil, pset, numeric):
    r = hil("step-force", "--numeric", numeric, *SETS[pset])
    assert_clean(r)
    c = scenario_checks("step-force")
    log = RunLog(r.log)
    p = log.p
    F = p["scenario.force"]
    first = log.event_cycle("external force")
    # the payload's steady displacement is F / (M K_pmd); the controller never hears of F
    moved = log.truth["x_m"][-500:].mean() - log.rest_position(first)
    assert moved == pytest.approx(F / (theory.true_M(p) * p["ctl.kpmd"]), rel=c["deviation_rel"])
    assert r.figures["steady_deviation_m"] == pytest.approx(moved, abs=0.5e-6)
    # the arms then carry -F by the feedback share on top of the squeeze
    _, a_fb = theory.shares(p)
    d1, d2 = log.truth["defl1"][-500:].mean(), log.truth["defl2"][-500:].mean()
    assert d1 == pytest.approx((p["ctl.f_in"] - a_fb * F) / p["plant.k1"], rel=c["deflection_rel"])
    assert d2 == pytest.approx(-(p["ctl.f_in"] + (1 - a_fb) * F) / p["plant.k2"], rel=c["deflection_rel"])
    assert r.figures["spring_deflection_m"] == pytest.approx([d1, d2], rel=1e-9)
    assert r.rc == 0, r.out


@pytest.mark.parametrize("numeric", NUMERIC)
@pytest.mark.parametrize("pset", list(SETS))
def test_transport_tracks_the_commanded_move_with_a_steady_squeeze(hil, pset, numeric):
    r = hil("transport", "--numeric", numeric, *SETS[pset])
    assert_clean(r)
    c = scenario_checks("transport")
    log = RunLog(r.log)
    p = log.p
    first = log.command_cycle("MOVE")
    x_md, _, _ = payload_target(log, first)
    end = first + 1 + round(p["scenario.duration"] / PERIOD) + 500
    err = log.truth["x_m"][first + 1:end] - x_md[first + 1:end]
    assert np.abs(err).max() <= c["max_tracking_error_m"]
    assert r.figures["max_tracking_error_m"] == pytest.approx(np.abs(err).max(), abs=0.2e-6)
    f_in = theory.internal_force(p, log.truth["f1"][first + 1:end], log.truth["f2"][first + 1:end])
    assert np.abs(f_in - p["ctl.f_in"]).max() <= c["internal_force_rel"] * p["ctl.f_in"]
    # and it did move: the payload ends the scenario's distance from where it rested
    assert log.truth["x_m"][-1] - log.rest_position(first) == pytest.approx(p["scenario.distance"], abs=20e-6)
    assert not r.report["payload_dropped"]
    assert r.rc == 0, r.out


@pytest.mark.parametrize("numeric", NUMERIC)
def test_disturbed_transport_settles_then_tracks(hil, numeric):
    r = hil("disturbed-transport", "--numeric", numeric)
    assert_clean(r)
    c = scenario_checks("disturbed-transport")
    log = RunLog(r.log)
    first = log.command_cycle("MOVE") + 1
    s = settling_figures(log, first, round(c["settle_window_s"] / PERIOD), int(c["settle_filter_samples"]))
    # on this testbed the move's own tracking error stays far inside the 2 %
    # band, and the disturbance settles as the designed system does
    assert s["payload"] == pytest.approx(s["exp_payload"], rel=c["settle_rel"])
    assert_the_hil_band_and_design(r.figures, s)
    x_md, _, _ = payload_target(log, first - 1)
    # tracking is judged once the designed system has brought the disturbance
    # under a quarter of the tolerance (and no earlier than tracking_from_s)
    d = np.abs(s["des_payload"])
    t_decay = (np.nonzero(d > 0.25 * c["max_tracking_error_m"])[0][-1] + 1) * PERIOD
    assert r.figures["tracking_from_s"] == pytest.approx(max(c["tracking_from_s"], t_decay), abs=1.5e-3)
    a = first + round(r.figures["tracking_from_s"] / PERIOD)
    end = first + round(log.p["scenario.duration"] / PERIOD) + 500
    assert np.abs(log.truth["x_m"][a:end] - x_md[a:end]).max() <= c["max_tracking_error_m"]
    assert r.rc == 0, r.out


@pytest.mark.parametrize("numeric", NUMERIC)
def test_insert_presses_with_the_force_of_the_set_compliance(hil, numeric):
    r = hil("insert", "--numeric", numeric)
    assert_clean(r)
    c = scenario_checks("insert")
    log = RunLog(r.log)
    p = log.p
    # the target lies beyond the wall by F (1 / (M K_pmd) + 1 / k_wall): the set
    # compliance in series with the wall then presses with F at rest
    contact = p["plant.wall_x"] - p["plant.payload_width"] / 2
    kpm, kw, F = theory.true_M(p) * p["ctl.kpmd"], p["plant.wall_k"], p["scenario.force"]
    # the carry (MOVE) to 2 mm before the wall, then the slow INSERT: where
    # the commanded target ends, from the rest before the carry
    x_md, _, _ = payload_target(log, log.command_cycle("MOVE"))
    assert [op for _, op, _ in log.accepted if op in ("MOVE", "INSERT")] == ["MOVE", "INSERT"]
    assert x_md[-1] == pytest.approx(contact + F * (1 / kpm + 1 / kw), abs=1e-9)
    pressed = -log.truth["f_wall"][-500:].mean()
    assert pressed == pytest.approx(F, rel=c["contact_force_rel"])
    assert r.figures["contact_force_n"] == pytest.approx(pressed, rel=1e-9)
    assert r.rc == 0, r.out


@pytest.mark.parametrize("numeric", NUMERIC)
def test_grasp_closes_ramps_and_holds_the_squeeze(hil, numeric):
    r = hil("grasp", "--numeric", numeric)
    assert_clean(r)
    c = scenario_checks("grasp")
    log = RunLog(r.log)
    p = log.p
    first = log.event_cycle("hold the grasp") + 1
    f_in = theory.internal_force(p, log.truth["f1"][first:], log.truth["f2"][first:])
    assert np.abs(f_in - p["ctl.f_in"]).max() <= c["internal_force_rel"] * p["ctl.f_in"]
    assert abs(log.truth["z_m"][-1] - log.truth["z_m"][first]) <= c["creep_m"]
    # friction must carry the weight: each pad pushes above m g / (2 mu)
    n = np.minimum(log.truth["n1"][first:], log.truth["n2"][first:])
    assert n.min() > p["plant.payload_mass"] * p["plant.gravity"] / (2 * p["plant.mu"])
    assert r.rc == 0, r.out


@pytest.mark.parametrize("numeric", NUMERIC)
def test_drop_is_detected_and_the_axes_keep_where_they_were(hil, numeric):
    r = hil("drop", "--numeric", numeric)
    assert_clean(r)
    log = RunLog(r.log)
    p = log.p
    # the pads' friction falls below what the squeeze needs: mu 2 F_in < m g
    assert p["scenario.mu_drop"] * 2 * p["ctl.f_in"] < p["plant.payload_mass"] * p["plant.gravity"]
    dropped = np.nonzero(log.truth["dropped"])[0]
    assert len(dropped), "the payload never fell"
    # the controller's heartbeat reports the fault PAYLOAD_LOST after the friction fell; it was
    # holding, so it holds both axes where they were (SAFE_HOLD) instead of switching them off
    faults = [(cy, hb) for cy, hb in log.controller_frames("HB_CTRL") if str(hb["fault"]) != "NONE"]
    assert faults and str(faults[0][1]["fault"]) == "PAYLOAD_LOST" and str(faults[0][1]["state"]) == "SAFE_HOLD"
    cycle = faults[0][0]
    assert cycle >= log.event_cycle("friction falls")
    for axis in ("x1", "x2"):
        moved = np.abs(log.truth[axis][cycle:] - log.truth[axis][cycle]).max()
        assert moved < 1e-3, (axis, moved)
    assert log.truth["drive1_enabled"][-1] and log.truth["drive2_enabled"][-1]
    assert r.report["final_mode"] == "SAFE_HOLD"
    assert r.figures["drop_detected"]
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
