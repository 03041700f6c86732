"""The control core on an emulated Cortex-M4 (QEMU mps2-an386, -icount) on a
whole recorded HIL run: the fixed-point build gives the host fixed-point
build's frames byte for byte in every cycle, the float build on the FPU the
host float build's currents within the replay tolerance (0.5 % of the current
limit), and the instruction counts it reports are on QEMU's scale of one
instruction per virtual nanosecond (25 MHz SysTick: 40 per count)."""
import json
import subprocess
import sys

import pytest

from conftest import build_target

TOOL = [sys.executable, "-m", "tandem_tools", "target-replay"]
# a stiffer, lighter testbed with other gains and squeeze (the off-nominal set every scenario is run on)
OTHER = {"plant.payload_mass": 0.15, "plant.k1": 2500, "plant.k2": 4000, "plant.c1": 1, "plant.c2": 3,
         "ctl.kpmd": 2500, "ctl.kvmd": 100, "ctl.kp1d": 40000, "ctl.kv1d": 400, "ctl.kp2d": 40000, "ctl.kv2d": 400,
         "ctl.f_in": 4, "ctl.alloc": 0.6}


@pytest.fixture(scope="module")
def images():
    for numeric in ("fixed", "float"):
        build_target("an386", "--numeric", numeric)


def replay(tmp_path, log, numeric):
    out = tmp_path / f"{numeric}.json"
    p = subprocess.run(TOOL + [str(log), "--no-build", "--numeric", numeric, "--json", str(out)], capture_output=True, text=True,
                       timeout=900)
    return p, (json.loads(out.read_text()) if out.exists() else None)


@pytest.mark.parametrize("testbed", ["default", "stiff-light"])
def test_the_fixed_point_core_on_the_cortex_m4_matches_the_host_bit_for_bit_over_a_transport_run(
        images, hil, tmp_path, testbed):
    sets = [] if testbed == "default" else [a for k, v in OTHER.items() for a in ("--set", f"{k}={v}")]
    r = hil("transport", "--numeric", "fixed", "--bus", "inproc", *sets)
    assert r.rc == 0 and r.report["passed"], r.out
    p, res = replay(tmp_path, r.log, "fixed")
    assert p.returncode == 0 and res["ok"], p.stdout + p.stderr
    assert res["cycles"] == res["target_cycles"] == res["identical_cycles"] == r.report["cycles"]
    # the clock's scale, measured in the image on a loop of known length: QEMU's -icount shift=0
    # (1 instruction per ns) against the 25 MHz system clock SysTick counts
    assert res["instructions_per_count"] == pytest.approx(40.0, rel=1e-3)
    # every cycle does work (decoding, the step): hundreds of instructions at least
    assert res["control"]["mean"] > 500
    # the move's grasp check (1001 instants of a 1 s move) spans ceil(1001 / 16) = 63 cycles, a slice each
    assert res["checking"]["n"] == 63
    assert res["control"]["n"] + res["checking"]["n"] == r.report["cycles"]
    # the target's goal at 170 MHz and CPI 1.5: every step under 10 % of the 1 ms period; and no cycle of the
    # run, a slice of the check or a request on top, takes half of it
    assert res["control"]["max"] * 1.5 / 170e6 < 0.1e-3
    assert res["cycle_max"] * 1.5 / 170e6 < 0.5e-3


def test_the_float_core_on_the_fpu_stays_within_the_replay_tolerance_of_the_host_float_build(images, hil, tmp_path):
    r = hil("transport", "--bus", "inproc")
    assert r.rc == 0 and r.report["passed"], r.out
    p, res = replay(tmp_path, r.log, "float")
    assert p.returncode == 0 and res["ok"], p.stdout + p.stderr
    assert res["cycles"] == res["target_cycles"] == r.report["cycles"]
    assert res["max_current_diff_pct"] <= 0.5
    # the target's goal holds for the float build in every cycle, the move's check slices and requests included:
    # under 10 % of the 1 ms period at 170 MHz and CPI 1.5
    assert res["checking"]["n"] == 63 and res["cycle_max"] * 1.5 / 170e6 < 0.1e-3


def test_a_log_that_is_not_there_or_not_a_run_is_refused_with_its_reason(images, tmp_path):
    p = subprocess.run(TOOL + [str(tmp_path / "none.lcm"), "--no-build"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "no log at" in p.stderr
    junk = tmp_path / "junk.lcm"
    junk.write_bytes(b"\0" * 100)
    p = subprocess.run(TOOL + [str(junk), "--no-build"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "exporting the log's inputs failed" in p.stderr and "Traceback" not in p.stderr
