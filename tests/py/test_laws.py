"""The thesis's law against the alternatives of 3.2.2 and 3.5 (ctl.law,
docs/laws.md) on the HIL: each alternative does what its literature says on
its own (no strawman), the measured orderings of ./tandem compare hold with
margins taken from the measurement, and the rigid law fails on elastic tips
as section 3.6 argues, at the rate a linear model of eqs. 3-14, 3-15, 3-24
with the springs put back predicts."""
import subprocess

import numpy as np
import pytest

from conftest import ROOT, run_hil
from tandem_tools import compare, lcmlog

F_IN, W, KPD = 8.0, 4.7479, 1e4  # params.csv defaults: ctl.f_in, model.W1 = W2, ctl.kp1d = kp2d
K1, K2, M = 800.0, 1200.0, 0.6


def truth(log):
    msgs, _ = lcmlog.read(log)
    tr = lcmlog.table(msgs["TANDEM_TRUTH"])
    tr["t"] = tr["utime"] * 1e-6
    return tr


def at_rest(tr, last=0.5):
    return tr["t"] > tr["t"][-1] - last


@pytest.fixture(scope="module")
def transport(tmp_path_factory):
    """every law on transport, fixed point, the default testbed (as ./tandem compare runs it)"""
    res = compare.compare(["transport"], compare.LAW_NAMES, jobs=2, with_cost=False,
                          workdir=str(tmp_path_factory.mktemp("compare")))
    return {r["law"]: r for r in res["rows"]}


def test_virtual_target_grasp_squeezes_by_the_servo_stiffness_times_what_is_left_of_its_offset(tmp_path):
    run = run_hil(tmp_path, "grasp", "--set", "ctl.law=virtual-target")
    assert run.rc == 0, run.out
    tr = truth(run.log)
    w = at_rest(tr)
    for i, k in ((1, K1), (2, K2)):
        ks = W * KPD - k  # servo stiffness, the spring counted in as eq. 3-41 counts it
        d = F_IN * (1 / k + 1 / ks)  # the target's offset inside the payload
        push = abs(np.mean(tr[f"f{i}"][w]))
        defl = abs(np.mean(tr[f"defl{i}"][w]))
        assert push == pytest.approx(F_IN, rel=0.02)
        assert push == pytest.approx(ks * (d - defl), rel=0.03)  # the servo's push, not the law's feedforward


def test_pd_leader_settles_off_by_the_internal_force_over_its_servo_stiffness_and_kim_cancels_it(tmp_path):
    offset = {}
    for law in ("leader-follower", "leader-follower-kim"):
        run = run_hil(tmp_path, "grasp", "--set", f"ctl.law={law}", name=law)
        assert run.rc == 0, run.out
        tr = truth(run.log)
        w = at_rest(tr)
        # the hold target is where the stand held the payload when the squeeze was on
        held = tr["x_m"][np.argmax(tr["t"] >= 0.5)]
        offset[law] = np.mean(tr["x_m"][w]) - held
        # the follower holds the internal force at rest
        assert -np.mean(tr["f2"][w]) == pytest.approx(F_IN, rel=0.02)
    expected = -F_IN / (W * KPD - K1)  # [Kim 1990]: a PD leader under the internal force, -171 um here
    assert offset["leader-follower"] == pytest.approx(expected, rel=0.1)
    assert abs(offset["leader-follower-kim"]) < 0.1 * abs(expected)


def test_rigid_law_is_refused_before_anything_moves(tmp_path):
    run = run_hil(tmp_path, "transport", "--set", "ctl.law=rigid")
    assert run.rc == 4, run.out
    assert "REFUSED_LAW_UNSTABLE" in run.report["refusals"][0]
    tr = truth(run.log)
    assert np.max(np.abs(tr["x1"] - tr["x1"][0])) < 1e-5 and np.max(np.abs(tr["x_m"])) < 1e-5


def rigid_model_modes(kvmd=60.0, kpmd=900.0, c=2.0):
    """eqs. 3-14, 3-15, 3-24 on two carriages W joined to the payload M by the springs k_i, c_i, payload at rest:
    W x_i'' = share_i (-K_pm x_m - K_vm x_m') - F_i, F_i = k_i (x_i - x_m) + c (x_i' - x_m'), M x_m'' = F_1 + F_2"""
    kp, kv = (M + 2 * W) * kpmd, (M + 2 * W) * kvmd
    A = np.zeros((6, 6))
    A[0, 3] = A[1, 4] = A[2, 5] = 1
    for i, k in enumerate((K1, K2)):
        A[3 + i, 2] += (-0.5 * kp + k) / W
        A[3 + i, 5] += (-0.5 * kv + c) / W
        A[3 + i, i] -= k / W
        A[3 + i, 3 + i] -= c / W
        A[5, i] += k / M
        A[5, 3 + i] += c / M
        A[5, 2] -= k / M
        A[5, 5] -= c / M
    return np.linalg.eigvals(A)


def test_rigid_law_on_elastic_tips_loses_the_grasp_at_the_rate_the_springs_predict(tmp_path):
    """With the refusal waived (ctl.law_check=0) the rigid law runs: once the stand is removed, the payload's mode
    against the carriages grows as the linear model's unstable pair says (3.6's argument, measured)."""
    ev = rigid_model_modes()
    grow = ev[np.argmax(ev.real)]
    assert grow.real > 10  # about +20 rad/s at 69 rad/s on the default testbed
    run = run_hil(tmp_path, "grasp", "--set", "ctl.law=rigid", "--set", "ctl.law_check=0")
    assert run.rc == 1 and run.report["final_mode"] == "SAFE_HOLD", run.out  # the payload sensor lost it
    tr = truth(run.log)
    t0 = 0.742  # stand removed (grasp.scn: HOLD at 0.54 s, the stand 0.2 s later)
    w = (tr["t"] > t0) & (tr["t"] < t0 + 0.3)
    x = tr["x_m"][w] - tr["x_m"][w][0]
    t = tr["t"][w]
    big = np.argmax(np.abs(x) > 5e-3)  # before the pads let go
    x, t = x[:big], t[:big]
    peaks = [j for j in range(1, len(x) - 1) if abs(x[j]) >= abs(x[j - 1]) and abs(x[j]) > abs(x[j + 1])
             and abs(x[j]) > 50e-6]
    assert len(peaks) >= 3, x
    period = 2 * np.mean(np.diff(t[peaks]))  # peaks of |x|: two per period
    rate = np.polyfit(t[peaks], np.log(np.abs(x[peaks])), 1)[0]
    assert 2 * np.pi / period == pytest.approx(abs(grow.imag), rel=0.25)
    assert 0.5 * grow.real < rate < 2 * grow.real


def test_elastic_law_tracks_and_holds_the_squeeze_far_better_than_each_alternative_during_transport(transport):
    e = transport["elastic"]
    assert e["outcome"] == "passed"
    for law in ("virtual-target", "leader-follower", "leader-follower-kim"):
        r = transport[law]
        assert r["outcome"] in ("passed", "failed"), r  # held, judged against the thesis's tolerances
        # measured: 85x and more on the tracking error, 15x and more on the internal force
        assert r["max_tracking_error_m"] > 20 * e["max_tracking_error_m"], law
        assert r["rms_tracking_error_m"] > 20 * e["rms_tracking_error_m"], law
        assert r["internal_force_max_dev_n"] > 5 * e["internal_force_max_dev_n"], law
        assert r["internal_force_rms_dev_n"] > 5 * e["internal_force_rms_dev_n"], law
        assert r["residual_vibration_m"] > 5 * e["residual_vibration_m"], law
    assert transport["rigid"]["outcome"] == "refused"


def test_on_elastic_tips_leader_follower_is_worse_than_the_virtual_target_unlike_table_3_1(transport):
    """Table 3.1 ranks leader/follower (triangle) above the virtual target (cross) in accuracy and internal force.
    On spring tips the position-controlled leader holds the payload on one spring (k_1 alone, lightly damped) where
    the virtual target holds it between two: measured 2.9x the tracking error and 7.7x the internal force's swing."""
    lf, vt = transport["leader-follower"], transport["virtual-target"]
    assert lf["max_tracking_error_m"] > 2 * vt["max_tracking_error_m"]
    assert lf["internal_force_max_dev_n"] > 4 * vt["internal_force_max_dev_n"]


def test_follower_on_the_trajectory_tracks_like_the_elastic_law_and_swings_the_symmetric_squeeze_by_half_m_a(
        transport):
    """3.4.2's follower gets the trajectory too: the allocation at its extreme (all of the net force on arm 1),
    so it tracks as the elastic law does while (F_1 - F_2)/2 moves by M a / 2 with the acceleration."""
    t, e = transport["leader-follower-traj"], transport["elastic"]
    assert t["outcome"] == "passed"
    assert t["max_tracking_error_m"] < 2 * e["max_tracking_error_m"] + 5e-6
    a_max = 0.1 / (1.0 - 0.2) / 0.1  # transport.scn: 0.1 m in 1 s, 0.2 s blends (ctl_traj.h: v / T, T = 0.1 s)
    assert t["internal_force_max_dev_n"] == pytest.approx(M * a_max / 2, rel=0.1)


@pytest.mark.parametrize("value", ["bogus", "1.5", "6", "-1"])
def test_a_law_that_is_not_one_is_bad_input_naming_the_key(tmp_path, value):
    run = run_hil(tmp_path, "grasp", "--set", f"ctl.law={value}")
    assert run.rc == 2 and "ctl.law" in run.out, run.out


def test_compare_refuses_an_unknown_law_and_prints_every_table(tmp_path):
    p = subprocess.run([str(ROOT / "tandem"), "compare", "transport", "--laws", "elastic,nope"], capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 2 and "nope" in p.stderr
    for args, words in ((["--set", "plant.k1=5"], "plant.k1"), (["--plot", "/dev/full/x"], "cannot make")):
        p = subprocess.run([str(ROOT / "tandem"), "compare", "transport", "--laws", "elastic", "--no-cost", *args],
                           capture_output=True, text=True, timeout=120)
        assert p.returncode == 2 and words in p.stderr and "Traceback" not in p.stderr, p.stderr
    p = subprocess.run([str(ROOT / "tandem"), "compare", "step-force", "--laws", "elastic,virtual-target", "--no-cost",
                        "--plot", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert "step-force:" in p.stdout and "virtual-target" in p.stdout and "tuning:" in p.stdout
    assert (tmp_path / "step-force-laws.png").stat().st_size > 10000


@pytest.mark.parametrize("law", ["rigid", "virtual-target", "leader-follower", "leader-follower-kim",
                                 "leader-follower-traj"])
def test_every_law_on_random_testbeds_holds_the_payload_or_is_refused(law, capsys):
    """The property test of the envelope (examples/sweep/envelope.toml) under each alternative law: every run holds
    the payload to the end (its figures judged against the elastic law's tolerances may fail: the law is what is
    measured) or is refused up front with a name; none loses the grasp or faults."""
    import os
    from tandem_tools import sweep
    spec = sweep.load_spec(ROOT / "examples" / "sweep" / "envelope.toml")
    spec["draws"] = int(os.environ.get("TANDEM_LAW_DRAWS", "40"))
    spec["draw_seed"] = int(os.environ.get("TANDEM_PROPERTY_SEED", "20261215"))
    spec["scenarios"] = ["grasp", "transport", "disturbed-transport", "step-force", "insert"]
    spec["params"]["ctl.law"] = compare.law_number(law)
    rows = sweep.run_spec(spec, workers=2)
    with capsys.disabled():
        print(f"\n{law}: {spec['draws']} draws, draw seed {spec['draw_seed']}")
        print(sweep.summary_text(sweep.summary(rows)))
    assert len(rows) == spec["draws"] * len(spec["scenarios"])
    if law == "rigid":  # refused up front on every testbed, each time with a name
        named = ("REFUSED_", "refused (the scenario, on this testbed)")
        assert all(r["outcome"] == "refused" and any(n in r["reason"] for n in named) for r in rows), rows
        return
    held = [r for r in rows if r["outcome"] in ("passed", "failed")]
    assert len({r["draw"] for r in held}) >= 3, "some drawn testbeds should run (most are refused for any law)"
    bad = [(r["draw"], r["scenario"], r["outcome"], r["reason"], r["final_mode"]) for r in rows
           if r["outcome"] not in ("passed", "failed", "refused") or r["payload_dropped"]
           or r["final_mode"] in ("SAFE_HOLD", "FAULT")]
    assert not bad, bad


LIGHT_STIFF = ["--set", "plant.payload_mass=0.15", "--set", "plant.k1=2500", "--set", "plant.k2=4000",
               "--set", "plant.c1=1", "--set", "plant.c2=3", "--set", "ctl.kpmd=2500", "--set", "ctl.kvmd=100",
               "--set", "ctl.kp1d=40000", "--set", "ctl.kv1d=400", "--set", "ctl.kp2d=40000", "--set", "ctl.kv2d=400",
               "--set", "ctl.f_in=4", "--set", "ctl.alloc=0.6"]


def test_a_virtual_target_insertion_that_would_unload_the_far_pad_is_refused_before_it_presses(tmp_path):
    """The virtual target presses by moving its targets on, with no press limit: on stiff springs with a small
    squeeze its offsets are short (1.0 mm on pad 2 here), and an insertion 4.7 mm on would leave pad 2 with
    F_in - D / (1/k_2 + 1/K_p2) < 0 N had the payload stopped: refused (it pressed the far pad to 0 N before).
    On the default testbed (6.8 mm of offset) the same insertion runs and keeps both pads pushing."""
    run = run_hil(tmp_path, "insert", "--set", "ctl.law=virtual-target", *LIGHT_STIFF, name="stiff")
    assert run.rc == 4 and "INSERT" in run.report["refusals"][0] and "REFUSED_PAD2_PUSH" in run.report["refusals"][0]
    assert run.report["min_pad_force_n"] > 3
    run = run_hil(tmp_path, "insert", "--set", "ctl.law=virtual-target", name="default")
    assert run.rc in (0, 1) and not run.report["refusals"] and run.report["min_pad_force_n"] > 3, run.out
