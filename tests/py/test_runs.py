"""Tier 3: whole runs over the real transports, determinism, bad input and faults."""
import os
import re
import socket
import subprocess
import threading
import time

import pytest

from conftest import HIL, SCENARIOS, run_hil


def test_lock_step_with_the_same_seed_gives_byte_identical_logs(tmp_path):
    for bus in ("hub", "inproc"):
        a = run_hil(tmp_path, "disturbed-transport", "--bus", bus, "--seed", "7", name=f"{bus}-a")
        b = run_hil(tmp_path, "disturbed-transport", "--bus", bus, "--seed", "7", name=f"{bus}-b")
        assert a.rc == 0 and b.rc == 0, a.out + b.out
        assert a.log.read_bytes() == b.log.read_bytes(), bus
    # and the seed matters: another seed gives other sensor noise
    c = run_hil(tmp_path, "disturbed-transport", "--bus", "inproc", "--seed", "8", name="c")
    assert c.log.read_bytes() != b.log.read_bytes()


def test_hub_and_inproc_runs_agree(tmp_path):
    a = run_hil(tmp_path, "step-force", "--bus", "hub", name="hub")
    b = run_hil(tmp_path, "step-force", "--bus", "inproc", name="inproc")
    assert a.rc == 0 and b.rc == 0
    # same firmware, same frames: the figures are the same to the last digit
    assert a.figures == b.figures


def test_socketcan_run_uses_the_kernel_bus_or_says_why_not(tmp_path):
    """Where this kernel has no AF_CAN (or no vcan0) the run stops at once with
    a message saying so and what to do; the SocketCAN path itself runs in the
    vcan VM suite (test_vcan.py)."""
    try:
        s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
        s.close()
        have = subprocess.run(["ip", "link", "show", "vcan0"], capture_output=True).returncode == 0
    except (AttributeError, OSError):
        have = False
    if have:
        r = run_hil(tmp_path, "transport", "--bus", "socketcan:vcan0")
        assert r.rc == 0, r.out
        return
    t0 = time.monotonic()
    r = run_hil(tmp_path, "grasp", "--bus", "socketcan:vcan0")
    assert time.monotonic() - t0 < 30  # a clear error, no hang
    assert r.rc == 3 and "SocketCAN" in r.out or "no CAN interface" in r.out, r.out
    assert "vcan" in r.out


@pytest.mark.parametrize("text,key", [
    ("kind = transport\nplant.k9 = 3\n", "plant.k9"),
    ("kind = transport\nplant.k1 = soft\n", "plant.k1"),
    ("kind = transport\nplant.k1 = -5\n", "plant.k1"),
    ("kind = teleport\n", "teleport"),
    ("kind = transport\njust words\n", "just words"),
    ("plant.k1 = 900\n", "kind"),
])
def test_malformed_scenario_exits_2_naming_the_key(tmp_path, text, key):
    sc = tmp_path / "bad.scn"
    sc.write_text(text)
    p = subprocess.run([str(HIL), "run", str(sc)], capture_output=True, text=True, timeout=30)
    assert p.returncode == 2
    assert key in p.stderr


@pytest.mark.parametrize("kv,key", [("ctl.kpmd=-1", "ctl.kpmd"), ("nope.x=1", "nope.x"), ("plant.mu", "plant.mu"),
                                    ("ctl.alloc=lopsided", "ctl.alloc")])
def test_bad_set_exits_2_naming_the_key(kv, key):
    p = subprocess.run([str(HIL), "run", str(SCENARIOS / "grasp.scn"), "--set", kv], capture_output=True, text=True,
                       timeout=30)
    assert p.returncode == 2
    assert key in p.stderr


def test_killed_firmware_makes_the_drives_time_out_and_the_run_fail_clearly(tmp_path):
    t0 = time.monotonic()
    r = run_hil(tmp_path, "transport", "--set", "scenario.kill_at=1.2", "--set", "plant.cmd_timeout=10",
                "--cycle-timeout-ms", "200")
    assert time.monotonic() - t0 < 60  # never hangs
    assert r.rc == 3, r.out
    rep = r.report
    assert rep["missed_cycles"] > 0
    # the drives disabled themselves 10 silent cycles after the last command
    assert rep["drive_timeout_cycle"] > 0
    import lcm
    from tandem_tools import lcmlog
    msgs, _ = lcmlog.read(r.log)
    events = [(e.kind, e.text) for e in msgs["TANDEM_EVENT"]]
    assert any("killed" in t for _, t in events)
    assert any("disabled themselves" in t for _, t in events)
    truth = msgs["TANDEM_TRUTH"]
    first_missed = next(i for i, (k, t) in enumerate(events) if "no command" in t)
    on = [m.drive1_enabled for m in truth]
    kill_cycle = 1200
    # enabled until the kill, disabled within the timeout (+1 cycle of hold) after it
    assert all(on[kill_cycle - 50:kill_cycle - 1])
    off_at = next(i for i in range(kill_cycle, len(on)) if not on[i])
    assert off_at - kill_cycle <= 10 + 2
    assert "missed" in r.out and "timed out" in r.out


def test_realtime_mode_paces_by_the_wall_clock(tmp_path):
    t0 = time.monotonic()
    r = run_hil(tmp_path, "grasp", "--realtime")
    wall = time.monotonic() - t0
    assert r.rc == 0, r.out
    assert r.report["wall_s"] >= 0.95 * r.report["sim_s"]
    assert wall >= r.report["sim_s"]


SCENARIO_NAMES = sorted(p.stem for p in SCENARIOS.glob("*.scn"))


@pytest.mark.parametrize("scenario", SCENARIO_NAMES)
def test_verdicts_and_figures_do_not_depend_on_the_debug_trace(tmp_path, scenario):
    """The HIL judges from the truth and the bus: with the host build's debug
    trace off the run gives the same verdict and the same figures to the bit."""
    on = run_hil(tmp_path, scenario, "--bus", "inproc", "--trace", name="on")
    off = run_hil(tmp_path, scenario, "--bus", "inproc", "--no-trace", name="off")
    assert on.rc == off.rc == 0, on.out + off.out
    assert on.report["passed"] and off.report["passed"]
    assert on.report["figures"] == off.report["figures"]
    from tandem_tools import lcmlog
    assert "TANDEM_CTL" in lcmlog.read(on.log)[0] and "TANDEM_CTL" not in lcmlog.read(off.log)[0]


@pytest.mark.parametrize("extra,key", [
    ("check.max_tracking_eror_m = 1\n", "check.max_tracking_eror_m"),   # a typo is not silently ignored
    ("check.internal_force_rel = inf\n", "check.internal_force_rel"),   # nor a tolerance that always passes
    ("kind = grasp\n", "kind"),                                        # nor a second kind
])
def test_a_scenario_file_with_a_bad_tolerance_or_key_exits_2_naming_it(tmp_path, extra, key):
    text = (SCENARIOS / "transport.scn").read_text()
    if key == "check.internal_force_rel":
        text = "\n".join(l for l in text.splitlines() if not l.startswith("check.internal_force_rel"))
    sc = tmp_path / "bad.scn"
    sc.write_text(text + "\n" + extra)
    p = subprocess.run([str(HIL), "run", str(sc), "--bus", "inproc"], capture_output=True, text=True, timeout=30)
    assert p.returncode == 2, p.stdout + p.stderr
    assert key in p.stderr and "bad.scn:" in p.stderr


def test_a_scenario_file_lacking_a_tolerance_its_kind_judges_with_exits_2():
    sc = SCENARIOS / "transport.scn"
    text = "\n".join(l for l in sc.read_text().splitlines() if not l.startswith("check.max_tracking_error_m"))
    import tempfile
    with tempfile.NamedTemporaryFile("w", suffix=".scn", delete=False) as f:
        f.write(text)
    try:
        p = subprocess.run([str(HIL), "run", f.name, "--bus", "inproc"], capture_output=True, text=True, timeout=30)
    finally:
        os.unlink(f.name)
    assert p.returncode == 2 and "needs 'check.max_tracking_error_m" in p.stderr, p.stderr
