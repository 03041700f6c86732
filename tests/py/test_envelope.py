"""Off the defaults: random testbeds across params.csv's ranges, the two testbeds
that once failed (a light payload on stiff springs; a soft spring squeezed
hard), and faults while holding. Every run passes its checks or is refused up
front with a named reason; a held payload is never let go."""
import os

import numpy as np
import pytest

from conftest import ROOT, SCENARIOS as SCENARIO_DIR, run_hil
from tandem_tools import lcmlog, sweep

SCENARIOS = sorted(p.stem for p in SCENARIO_DIR.glob("*.scn"))  # what the spec's "all" runs
# the names a refusal may give: the controller's statuses (DBC) or the HIL's scenario refusal
NAMED = ("REFUSED_", "refused (the scenario, on this testbed)")


def test_random_testbeds_pass_or_are_refused_with_a_reason_and_never_lose_the_payload(capsys):
    """>= 30 parameter sets drawn from examples/sweep/envelope.toml (every
    testbed parameter over its params.csv range, gains as poles, the squeeze
    inside what the drawn testbed allows), every scenario on each, on Dask.
    Rerun a failure with TANDEM_PROPERTY_SEED=<the seed printed>."""
    spec = sweep.load_spec(ROOT / "examples" / "sweep" / "envelope.toml")
    spec["draws"] = int(os.environ.get("TANDEM_PROPERTY_DRAWS", "80"))
    spec["draw_seed"] = int(os.environ.get("TANDEM_PROPERTY_SEED", "20261215"))
    rows = sweep.run_spec(spec, workers=2)
    with capsys.disabled():  # the table is for whoever runs the tests, failing or not
        print(f"\nproperty test: {spec['draws']} draws, draw seed {spec['draw_seed']} "
              f"(TANDEM_PROPERTY_SEED={spec['draw_seed']} reruns them)")
        print(sweep.summary_text(sweep.summary(rows)))
    assert len(rows) == spec["draws"] * len(SCENARIOS)
    feasible = {r["draw"] for r in rows if r["outcome"] == "passed"}
    # a fair share of the draws is a testbed the law can run (most refusals are
    # testbeds whose friction needs more squeeze than their springs can take)
    assert len(feasible) >= 0.1 * spec["draws"], "the envelope should hold feasible testbeds, not only refusals"
    bad = [r for r in rows if r["outcome"] not in ("passed", "refused")]
    assert not bad, [(r["draw"], r["scenario"], r["reason"]) for r in bad]
    unnamed = [r for r in rows if r["outcome"] == "refused" and not any(n in r["reason"] for n in NAMED)]
    assert not unnamed, unnamed
    # no payload dropped outside drop; no fault after a feasible pre-flight
    assert not [r for r in rows if r["payload_dropped"] and r["scenario"] != "drop"]
    faulted = [r for r in rows if r["scenario"] != "drop" and r["final_mode"] == "SAFE_HOLD"]
    assert not faulted, [(r["draw"], r["scenario"]) for r in faulted]
    # and where drop runs, it drops and the controller says so
    assert all(r["payload_dropped"] for r in rows if r["scenario"] == "drop" and r["outcome"] == "passed")


LIGHT_STIFF = ["--set", "plant.payload_mass=0.2", "--set", "plant.k1=3000", "--set", "plant.k2=2500",
               "--set", "plant.c1=4", "--set", "plant.c2=1", "--set", "ctl.kpmd=1600", "--set", "ctl.kvmd=80",
               "--set", "ctl.kp1d=22500", "--set", "ctl.kv1d=300", "--set", "ctl.kp2d=22500", "--set", "ctl.kv2d=300",
               "--set", "ctl.f_in=5", "--set", "ctl.alloc=0.3"]
SOFT_SQUEEZED = ["--set", "plant.k1=600", "--set", "ctl.f_in=10"]


@pytest.mark.parametrize("numeric", ["float", "fixed"])
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_a_lighter_payload_on_stiffer_springs_passes_every_scenario(tmp_path, scenario, numeric):
    # a light payload on stiff springs: it once failed vibration, disturbed-transport, insert and drop
    r = run_hil(tmp_path, scenario, "--bus", "inproc", "--numeric", numeric, *LIGHT_STIFF)
    assert r.rc == 0, r.out
    assert r.report["payload_dropped"] == (scenario == "drop")


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_a_softer_spring_with_a_larger_squeeze_passes_or_is_refused_before_it_moves(tmp_path, scenario):
    # a soft spring squeezed hard: 10 N on a 600 N/m spring is a 16.7 mm deflection,
    # inside the 17 mm limit at rest; a carry accelerating the payload adds to
    # it (the carry to the fixture, the transports) and is refused up front
    r = run_hil(tmp_path, scenario, "--bus", "inproc", *SOFT_SQUEEZED)
    rep = r.report
    assert rep["payload_dropped"] == (scenario == "drop"), r.out
    if r.rc == 4:
        assert rep["refused"] and "REFUSED_DEFLECTION1" in rep["refusals"][0], rep["refusals"]
        log = lcmlog.read(r.log)[0]
        truth = lcmlog.table(log["TANDEM_TRUTH"])
        assert rep["final_mode"] == "HOLD"
        if scenario != "disturbed-transport":
            # refused before anything moved: the payload rests where the grasp left it
            assert np.ptp(truth["x_m"][-200:]) < 1e-4
            return
        # Sim III's disturbance (a STEP: one instant, checked and taken at once) went in; the MOVE sent with
        # it, refused when its check was through, never started: the payload stays within the disturbance
        from theory import RunLog
        run = RunLog(r.log)
        c, _, d = next(x for x in run.commands if x[1] == "STEP")
        step = abs(d["mantissa"] * 10.0 ** d["exp10"])
        assert not [x for x in run.accepted if x[1] == "MOVE"]
        assert np.abs(truth["x_m"][c:] - run.rest_position(c)).max() <= 1.2 * step
    else:
        assert r.rc == 0, r.out
        assert scenario not in ("transport", "disturbed-transport", "insert")


FAULTS = {
    "deflection": ["--set", "fault.push_at=1.3"],          # a bump drives a spring past ctl.fault_defl
    "drive-timeout": ["--set", "fault.drive_stop_at=1.3"],  # drive 1 stops answering
    "sensor-timeout": ["--set", "fault.sensor_stop_at=1.3"],
}


@pytest.mark.parametrize("fault", list(FAULTS))
@pytest.mark.parametrize("scenario", [s for s in SCENARIOS if s != "drop"])
def test_a_fault_while_holding_keeps_the_payload_held(tmp_path, scenario, fault):
    """At 1.3 s every scenario holds the payload on friction alone; the fault
    sends the controller to SAFE_HOLD, which keeps both axes where they were:
    the drives stay enabled, both pads keep pushing, the payload stays up."""
    r = run_hil(tmp_path, scenario, "--bus", "inproc", *FAULTS[fault])
    rep = r.report
    assert rep is not None, r.out
    assert rep["final_mode"] == "SAFE_HOLD", r.out
    assert not rep["payload_dropped"], r.out
    log = lcmlog.read(r.log)[0]
    t = lcmlog.table(log["TANDEM_TRUTH"])
    p = dict(zip(log["TANDEM_PARAMS"][0].names, log["TANDEM_PARAMS"][0].values))
    assert t["drive1_enabled"][-1] and t["drive2_enabled"][-1]
    # both pads push at the end with at least the grasp's margin
    assert min(t["n1"][-1], t["n2"][-1]) >= p["ctl.grasp_margin"], (t["n1"][-1], t["n2"][-1])
    # and the payload has not slid down its pads since the fault (1.3 s)
    k = int(1.3 / 1e-3)
    assert abs(t["z_m"][-1] - t["z_m"][k]) < 1e-4
    # the controller said which fault it reacted to, on the bus (its heartbeat's fault)
    assert any("SAFE_HOLD" in e.text for e in log["TANDEM_EVENT"])


def test_a_bump_no_drive_could_hold_is_refused_up_front_with_its_physics(tmp_path):
    # 5 000 N/m springs: driving the softer 1.5x past ctl.fault_defl takes a bump whose force, with the
    # squeeze, the arm behind the payload meets through its spring; its drive gives 5 A x 31.4159 N/A
    # (params.csv) and its rail friction 1.5 N: 158.6 N. More than that pushes the arm back whatever a
    # controller does (measured before this check: the payload crept 5 mm and the run blamed the controller)
    stiff = ["--set", "plant.k1=5000", "--set", "plant.k2=5000", "--set", "model.k1=5000", "--set", "model.k2=5000"]
    r = run_hil(tmp_path, "grasp", "--bus", "inproc", *stiff, "--set", "fault.push_at=1.3", name="stiff")
    assert r.rc == 4, r.out
    assert "more than its drive holds (159 N" in r.out and "derived" in r.out, r.out
    assert not r.report["payload_dropped"] and "went to FAULT" not in r.out
    # set by hand the same: 200 N + 8 N is over 158.6 N; 140 N + 8 N is not, and the run goes on to the fault
    r = run_hil(tmp_path, "grasp", "--bus", "inproc", "--set", "fault.push_at=1.3", "--set", "fault.push_force=200",
                name="by_hand")
    assert r.rc == 4 and "a 200 N bump" in r.out and "derived" not in r.out, r.out
    r = run_hil(tmp_path, "grasp", "--bus", "inproc", "--set", "fault.push_at=1.3", "--set", "fault.push_force=140",
                name="holdable")
    assert r.rc != 4 and r.report["final_mode"] == "SAFE_HOLD" and not r.report["payload_dropped"], r.out


def test_a_set_force_below_the_noise_floor_is_refused_not_failed(tmp_path):
    # docs/hil.md: a force that would not stand 20 times above the position noise floor cannot be judged;
    # set by hand (1e-9 N once FAILED with "0.0006 mm vs 0.0000 mm") it is refused as a derived one is
    r = run_hil(tmp_path, "step-force", "--bus", "inproc", "--set", "scenario.force=1e-9")
    assert r.rc == 4 and "scenario.force sets a force of 1e-09 N" in r.out, r.out
