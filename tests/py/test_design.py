"""./tandem design: gains by the thesis's pole placement (eq. 3-41) on a
model, at the fastest poles the pre-flight's rules allow with a margin, or at
the user's, refused with the rule named. The controller's pre-flight and the
HIL's judges stay the judges: every scenario is run with the gains."""
import subprocess
import sys

import pytest

from calib import TRUTH, identify_and_calibrate, sets
from conftest import SCENARIOS, run_hil

DESIGN = [sys.executable, "-m", "tandem_tools", "design"]
KINDS = sorted(p.stem for p in SCENARIOS.glob("*.scn"))


def design(*args):
    return subprocess.run([*DESIGN, *map(str, args)], capture_output=True, text=True, timeout=120)


def gains(path):
    rows = [l.split(",") for l in path.read_text().splitlines() if l and not l.startswith(("#", "name,"))]
    return {r[0]: float(r[2]) for r in rows}


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory):
    """a testbed 10-40 % off nominal, calibrated from an identify run with the controller on the nominal model"""
    d = tmp_path_factory.mktemp("design")
    identify_and_calibrate(d, TRUTH, "--out", str(d / "cal.csv"))
    return d, d / "cal.csv"


def test_designed_gains_on_a_calibrated_testbed_off_nominal_pass_every_scenario(calibrated):
    d, cal = calibrated
    out = d / "gains.csv"
    p = design("--params", cal, "--out", out)
    assert p.returncode == 0, p.stdout + p.stderr
    g = gains(out)
    assert "model.k1" in g and "ctl.kpmd" in g  # the model's rows and the gains: one file for --params
    # critically damped (eq. 3-40): K_vd = 2 sqrt(K_pd); the arms 2.5 times (or more) faster than the payload
    assert g["ctl.kvmd"] == pytest.approx(2 * g["ctl.kpmd"] ** 0.5, rel=1e-4)
    assert g["ctl.kv1d"] == pytest.approx(2 * g["ctl.kp1d"] ** 0.5, rel=1e-4)
    assert g["ctl.kp1d"] ** 0.5 >= 2.5 * g["ctl.kpmd"] ** 0.5 * 0.999
    # faster than params.csv's gains (arms 100, payload 30 rad/s), and inside the period's rule (p T <= 0.25)
    assert 100 < g["ctl.kp1d"] ** 0.5 <= 250 and g["ctl.kpmd"] ** 0.5 > 30
    for kind in KINDS:
        r = run_hil(d, kind, "--bus", "inproc", "--params", str(out), *sets(TRUTH), name=kind)
        assert r.rc == 0, (kind, r.out)


def test_a_heavy_payload_at_its_own_squeeze_gets_slower_payload_poles_and_passes_every_scenario(tmp_path):
    """1 kg at 12 N: a payload error of 20 times the position sensor's noise
    would take more than half of the arms' current headroom at 80 rad/s (the
    vibration scenario was refused for it); the design slows the payload
    (measured 52.6 rad/s) and every scenario passes."""
    bed = {"plant.payload_mass": 1.0}
    cal = tmp_path / "model.csv"
    cal.write_text("name,unit,default,min,max,description\nmodel.M,kg,1.1,0.01,50,weighed\n")
    out = tmp_path / "gains.csv"
    p = design("--params", cal, "--set", "ctl.f_in=12", "--out", out)
    assert p.returncode == 0, p.stdout + p.stderr
    g = gains(out)
    assert 40 < g["ctl.kpmd"] ** 0.5 < 0.8 * 80 and g["ctl.f_in"] == 12
    for kind in KINDS:
        r = run_hil(tmp_path, kind, "--bus", "inproc", "--params", str(out), *sets(bed), name=kind)
        assert r.rc == 0, (kind, r.out)


def test_the_users_poles_give_the_gains_of_eq_3_40(tmp_path):
    out = tmp_path / "g.csv"
    p = design("--poles", "payload=40,0.8", "arms=150,1", "--out", out)
    assert p.returncode == 0, p.stdout + p.stderr
    g = gains(out)
    assert g["ctl.kpmd"] == pytest.approx(1600) and g["ctl.kvmd"] == pytest.approx(64)
    assert g["ctl.kp2d"] == pytest.approx(22500) and g["ctl.kv2d"] == pytest.approx(300)
    # each arm its own: arm 2 at 60 rad/s, and the payload (not given) 2.5 times slower than that slower arm
    p = design("--poles", "arm1=200,1", "arm2=60,0.9", "--out", out)
    assert p.returncode == 0, p.stdout + p.stderr
    g = gains(out)
    assert g["ctl.kp1d"] == pytest.approx(40000) and g["ctl.kv1d"] == pytest.approx(400)
    assert g["ctl.kp2d"] == pytest.approx(3600) and g["ctl.kv2d"] == pytest.approx(108)
    assert g["ctl.kpmd"] ** 0.5 == pytest.approx(60 / 2.5, rel=1e-3)
    assert "arm 1 200 rad/s zeta 1 and arm 2 60 rad/s zeta 0.9, payload 24 rad/s" in p.stdout, p.stdout
    assert "designed (arm 1 200 rad/s zeta 1 and arm 2 60 rad/s zeta 0.9, payload 24 rad/s zeta 1)" in out.read_text()


@pytest.mark.parametrize("poles,rule", [
    (["arms=400,1"], "REFUSED_TOO_FAST_FOR_PERIOD"),
    (["arms=150,1", "--set", "ctl.arm_obs_pole=250"], "REFUSED_OBSERVER_TOO_SLOW"),
    (["payload=80,1", "arms=120,1"], "REFUSED_ARMS_NOT_FASTER"),
    (["arms=20,1"], "REFUSED_SPRING_TOO_STIFF"),
])
def test_poles_the_rules_do_not_allow_are_refused_with_the_rule_named_and_nothing_written(tmp_path, poles, rule):
    out = tmp_path / "g.csv"
    p = design("--poles", *poles, "--out", out)
    assert p.returncode == 1 and rule in p.stderr, p.stdout + p.stderr
    assert not out.exists()


def test_a_model_that_leaves_an_arm_no_room_is_refused_by_name(tmp_path):
    """spring 1 so soft and viscous (100 N/m, c/k = 0.2 s) that its arm may not
    be faster than 1.5 k/c = 7.5 rad/s, while it must be sqrt(5 k_1 / W) =
    10.3 rad/s to be five times stiffer than the spring"""
    cal = tmp_path / "m.csv"
    cal.write_text("name,unit,default,min,max,description\nmodel.k1,N/m,100,1,1e6,x\nmodel.c1,N*s/m,20,0,20,x\n"
                   "ctl.f_in,N,1.5,0,50,x\n")
    p = design("--params", cal)
    assert p.returncode == 1 and "REFUSED_SPRING_TOO_STIFF" in p.stderr and "arm 1" in p.stderr, p.stdout + p.stderr


def test_springs_that_differ_get_each_arm_its_own_poles_and_the_scenarios_pass(tmp_path):
    """spring 1 at 400 N/m and 20 N*s/m: its arm may be no faster than 1.5 k/c
    = 30 rad/s and no slower than sqrt(5 k_1 / W) = 20.5 rad/s; with 0.8 of
    each both cannot hold, so it is placed at their geometric middle, 24.8
    rad/s. Arm 2 (1200 N/m, 2 N*s/m) keeps 0.8 of the period's 250 rad/s, and
    the payload is 2.5 times slower than arm 1. One pole for both arms would
    have had no room (the gate of spring 1 against the period's arm 2 needs)."""
    bed = {"plant.k1": 400, "plant.c1": 20, "ctl.f_in": 5}
    out = tmp_path / "g.csv"
    p = design("--set", "model.k1=400", "--set", "model.c1=20", "--set", "ctl.f_in=5", "--out", out)
    assert p.returncode == 0, p.stdout + p.stderr
    g = gains(out)
    w1 = (1.5 * 400 / 20 * (5 * 400 / 4.7479) ** 0.5) ** 0.5
    assert g["ctl.kp1d"] ** 0.5 == pytest.approx(w1, rel=1e-3) and g["ctl.kp2d"] ** 0.5 == pytest.approx(200)
    assert g["ctl.kpmd"] ** 0.5 == pytest.approx(w1 / 2.5, rel=1e-3)
    for kind in ("transport", "vibration", "step-force", "grasp"):
        r = run_hil(tmp_path, kind, "--bus", "inproc", "--params", str(out), *sets(bed), name=kind)
        assert r.rc == 0, (kind, r.out)


def test_a_squeeze_the_springs_cannot_give_is_refused_for_that_before_any_gains(tmp_path):
    """8 N on a 100 N/m spring deflects it 80 mm, beyond the 17 mm its travel
    leaves (ctl.fault_defl 18 mm less the 1 mm margin): a physical limit, named
    as the controller names it, whatever poles are asked for"""
    for extra in ([], ["--poles", "arms=150,1"]):
        p = design("--set", "model.k1=100", *extra)
        assert p.returncode == 1 and "REFUSED_DEFLECTION1" in p.stderr and "80 mm" in p.stderr, p.stdout + p.stderr


def test_bad_input_is_refused_in_one_line(tmp_path):
    (tmp_path / "cols.csv").write_text("name,value\nmodel.k1,900\n")
    (tmp_path / "bin.csv").write_bytes(b"\xff\xfe\x00name\x80\n")
    for args in (["--poles", "payload=fast"], ["--poles", "wrist=10,1"], ["--params", tmp_path / "none.csv"],
                 ["--set", "ctl.nothing=1"], ["--set", "model.c1=32"], ["--params", tmp_path / "cols.csv"],
                 ["--params", tmp_path / "bin.csv"], ["--set", "ctl.f_in"]):
        p = design(*args)
        assert p.returncode == 2 and p.stderr.count("\n") == 1 and "Traceback" not in p.stderr, (args, p.stderr)


def test_on_the_envelope_every_refusal_left_names_a_physical_limit(capsys):
    """examples/sweep/envelope-designed.toml: the property test's random
    testbeds (the same draws as envelope.toml's), the gains designed for each,
    every arm its own poles. No refusal by the law's design rules (arms not
    faster, too fast for the period, a servo not stiff enough, a spring too
    viscous, an observer too slow) is left: where the design finds no gains it
    is the squeeze the springs' travel or the currents cannot give (the
    squeeze window closed), and the controller, judging params.csv's gains
    there, names that first. Measured on 80 draws: 24 testbeds pass every
    scenario and 31 some, against 10 and 17 with envelope.toml's drawn poles;
    of the 49 that pass none 48 are refused for a spring's deflection (the
    window closed) and one for friction; the rest lose scenarios to the
    scenarios' own headroom."""
    from conftest import ROOT
    from tandem_tools import sweep
    spec = sweep.load_spec(ROOT / "examples" / "sweep" / "envelope-designed.toml")
    spec["draws"] = 40
    # one worker: two beside the other test worker's real-time rig runs starved them into faults in CI
    rows = sweep.run_spec(spec, workers=1)
    draws = {r["draw"] for r in rows}
    some = {r["draw"] for r in rows if r["outcome"] == "passed"}
    with capsys.disabled():
        print(f"\ndesigned gains: {len(some)} of {len(draws)} draws pass some scenario")
    assert not [r for r in rows if r["outcome"] not in ("passed", "refused")]
    rules = ("REFUSED_ARMS_NOT_FASTER", "REFUSED_TOO_FAST_FOR_PERIOD", "REFUSED_SPRING_TOO_STIFF",
             "REFUSED_SPRING_TOO_VISCOUS", "REFUSED_OBSERVER_TOO_SLOW")
    assert not [r for r in rows if any(p in r["reason"] for p in rules)]
    physical = ("REFUSED_DEFLECTION", "REFUSED_CURRENT")
    for d in draws:
        ps = next(r for r in rows if r["draw"] == d)
        why = sweep.design_refusal({k[6:]: v for k, v in ps.items() if k.startswith("param.")})
        assert all(w.startswith(physical) for w in why), (d, why)
    assert all(r["reason"] for r in rows if r["outcome"] == "refused")
    assert not [r for r in rows if r["payload_dropped"] and r["scenario"] != "drop"]
    assert len(some) >= 0.3 * len(draws), len(some)
