"""Tier 3: whole runs over the real transports, determinism, bad input and faults."""
import os
import re
import socket
import subprocess
import threading
import time

import can
import cantools
import pytest

from conftest import BUILD, HIL, ROOT, SCENARIOS, run_hil

DBC = ROOT / "firmware" / "proto" / "tandem.dbc"
HUB = BUILD / "host" / "tandem_hub"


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


@pytest.fixture
def hub():
    p = subprocess.Popen([str(HUB), "--port", "0"], stdout=subprocess.PIPE, text=True)
    line = p.stdout.readline()
    port = int(re.search(r":(\d+)$", line.strip()).group(1))
    yield port
    p.terminate()
    p.wait(timeout=10)


def test_a_python_can_socketcand_client_sees_the_cyclic_frames(tmp_path, hub):
    """Firmware and HIL as separate processes on a standalone hub; python-can's
    own socketcand interface listens in and cantools decodes with the DBC."""
    db = cantools.database.load_file(str(DBC))
    seen = {}
    decoded = {}
    stop = threading.Event()
    bus = can.Bus(interface="socketcand", host="127.0.0.1", port=hub, channel="can0")

    def listen():
        while not stop.is_set():
            m = bus.recv(timeout=0.2)
            if m is None:
                continue
            seen[m.arbitration_id] = seen.get(m.arbitration_id, 0) + 1
            if m.arbitration_id == 0x190 and 0x190 not in decoded:
                decoded[0x190] = db.decode_message(m.arbitration_id, m.data)

    t = threading.Thread(target=listen, daemon=True)
    t.start()
    r = run_hil(tmp_path, "transport", "--bus", f"hub:127.0.0.1:{hub}")
    time.sleep(0.5)
    stop.set()
    t.join(timeout=5)
    bus.shutdown()
    assert r.rc == 0, r.out
    cycles = r.report["cycles"]
    for fid in (0x080, 0x181, 0x182, 0x190, 0x200):
        # a listener that falls behind may lose frames at the hub, never stall the run
        assert seen.get(fid, 0) >= 0.9 * cycles, (hex(fid), seen.get(fid), cycles)
    assert set(decoded[0x190]) == {"defl1", "defl2", "payload_pos", "payload_present", "defl_ok", "pos_ok", "alive"}


def test_socketcan_run_uses_the_kernel_bus_or_says_why_not(tmp_path):
    has_af_can = hasattr(socket, "AF_CAN")
    try:
        s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW) if has_af_can else None
    except OSError as e:
        s = None
        reason = f"this kernel has no AF_CAN ({e})"
    else:
        reason = "socket module lacks AF_CAN"
    if s is None:
        r = run_hil(tmp_path, "grasp", "--bus", "socketcan:vcan0")
        assert r.rc == 3 and "SocketCAN" in r.out, r.out  # a clear error, no hang
        pytest.skip(f"SocketCAN backend not exercised: {reason} (the VM path is issue 4)")
    s.close()
    r = run_hil(tmp_path, "transport", "--bus", "socketcan:vcan0")
    assert r.rc == 0, r.out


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
