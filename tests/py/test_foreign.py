"""A bus that one client cannot take over: a realtime transport on the hub
while another client (python-can, as any tool would) sends what the issue
found to break it before: a ctl.f_in = 0 write during the move, a MODE
RELEASE while the payload hangs on friction, 300 DRIVE_CMDs at +5 A. The
controller obeys HOST_CMDs only from its host node (ctl.host_node in the
frame's host byte), the drives only DRIVE_CMDs that pass their end-to-end
check (tandem_e2e.h); the HIL reports each frame no node of the run sent, and
the run passes. The same write from the host node is taken."""
import json
import subprocess
import time

import can
import cantools
import pytest

from conftest import BUILD, HIL, ROOT, SCENARIOS
from tandem_tools.bus import open_bus
from tandem_tools.controller import Controller, default_host_node, schema

DBC = cantools.database.load_file(str(ROOT / "firmware" / "proto" / "tandem.dbc"))
CMD, DRIVE = DBC.get_message_by_name("HOST_CMD"), DBC.get_message_by_name("DRIVE_CMD")


def realtime_run(tmp_path, hub, scenario):
    """a --realtime run of the scenario on the hub, started (its process, its report's path)"""
    rep = tmp_path / "r.json"
    run = subprocess.Popen([str(HIL), "run", str(SCENARIOS / f"{scenario}.scn"), "--bus", f"hub:127.0.0.1:{hub}",
                            "--realtime", "--report", str(rep)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           text=True)
    return run, rep


def host_cmd(opcode, index, mantissa, host=0):
    return can.Message(arbitration_id=CMD.frame_id, is_extended_id=False, data=CMD.encode(
        {"opcode": opcode, "seq": 9, "index": index, "exp10": 0, "mantissa": mantissa, "host": host}))


def f_in_zero():
    yield 1.4, [host_cmd(1, schema()["ctl.f_in"][0], 0)]  # PARAM_WRITE ctl.f_in = 0, in the move


def release():
    yield 2.3, [host_cmd(3, 0, 6)]  # MODE RELEASE, held on friction alone


def crc8(data, crc=0xFF):
    """CRC-8 SAE J1850 (tandem_e2e.h), written here again from its definition"""
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def failing_drive_cmd(k):
    """+5 A on both axes, with a crc that fits no SYNC at all (a random one gets through 1 in 4 096)"""
    raw = DRIVE.encode({"current1": 5, "current2": 5, "enable1": 1, "enable2": 1, "mode": 0, "alive": k & 15,
                        "crc": 0})
    fits = {crc8(bytes([0x02, 0x00, s]) + raw[:5]) for s in range(256) if s & 0xF == k & 15}
    return raw[:5] + bytes([next(c for c in range(256) if c not in fits)])


def drive_flood():
    yield 1.4, [can.Message(arbitration_id=DRIVE.frame_id, is_extended_id=False, data=failing_drive_cmd(k))
                for k in range(300)]


@pytest.mark.parametrize("attack,what", [(f_in_zero, "a HOST_CMD from another host"),
                                         (release, "a HOST_CMD from another host"),
                                         (drive_flood, "a DRIVE_CMD failing its end-to-end check")])
def test_a_foreign_client_is_ignored_and_reported_and_the_run_passes(tmp_path, hub, attack, what):
    run, rep = realtime_run(tmp_path, hub, "transport")
    bus = open_bus(f"hub:127.0.0.1:{hub}")
    try:
        t0 = time.monotonic()
        for at, msgs in attack():
            time.sleep(max(0.0, at - (time.monotonic() - t0)))
            for m in msgs:
                bus.send(m)
                time.sleep(0.001)
        out = run.communicate(timeout=60)[0]
    finally:
        bus.shutdown()
    r = json.loads(rep.read_text())
    assert run.returncode == 0 and r["passed"] and not r["payload_dropped"], out
    n = {k: v for k, v in r["foreign_frames"].items() if k.startswith(what)}
    expected = 300 if attack is drive_flood else 1
    assert sum(n.values()) == expected, r["foreign_frames"]
    assert f"{what}" in out  # said as it happened, and in the summary


def test_the_same_write_from_the_host_node_while_idle_is_taken(tmp_path, hub):
    fw = subprocess.Popen([str(BUILD / "firmware" / "tandem_fw_float"), "--bus", f"hub:127.0.0.1:{hub}"],
                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(0.5)
        ctl = Controller(f"hub:127.0.0.1:{hub}")
        idx = schema()["ctl.f_in"][0]
        REPLY = DBC.get_message_by_name("HOST_REPLY")
        ok = REPLY.get_signal_by_name("status").choices
        names = {int(k): str(v) for k, v in ok.items()}
        assert names[ctl.request(1, idx, 6, 0)["status"]] == "OK"
        assert ctl.request(2, idx)["mantissa"] == 6
        other = Controller(f"hub:127.0.0.1:{hub}", host_node=default_host_node() + 1)
        assert names[other.request(1, idx, 0, 0)["status"]] == "NOT_HOST"
        assert ctl.request(2, idx)["mantissa"] == 6  # unchanged
        other.bus.shutdown()
        ctl.bus.shutdown()
    finally:
        fw.terminate()
        fw.wait(timeout=10)


def test_a_command_sent_as_the_host_node_by_another_client_fails_the_run_that_obeyed_it(tmp_path, hub):
    # the host byte is a label anyone can write: a MOVE of 50 mm sent as host 16 (the default
    # ctl.host_node) during the grasp's hold is obeyed, and the HIL, which never sent it, fails the run
    run, rep = realtime_run(tmp_path, hub, "grasp")
    bus = open_bus(f"hub:127.0.0.1:{hub}")
    try:
        time.sleep(1.3)
        bus.send(can.Message(arbitration_id=CMD.frame_id, is_extended_id=False, data=CMD.encode(
            {"opcode": 4, "seq": 9, "index": 0, "exp10": -3, "mantissa": 50, "host": default_host_node()})))
        out = run.communicate(timeout=60)[0]
    finally:
        bus.shutdown()
    r = json.loads(rep.read_text())
    assert run.returncode == 1 and not r["passed"], out
    assert "the controller obeyed 1 command(s) the HIL did not send, the first MOVE (seq 9)" in out
    assert r["foreign_frames"].get("a command the HIL did not send, obeyed by the controller") == 1


def test_params_read_beside_a_client_that_asks_with_its_next_sequence_number_reads_true_values(tmp_path, hub):
    # another client, as the host node, asks for ctl.f_in with the sequence number the reader will use next:
    # its answers carry the reader's seq. Matched by opcode and index too, none of them is taken
    import threading
    fw = subprocess.Popen([str(BUILD / "firmware" / "tandem_fw_float"), "--bus", f"hub:127.0.0.1:{hub}"],
                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    tool = [str(BUILD.parent / ".venv" / "bin" / "python"), "-m", "tandem_tools", "params", "read"]
    stop = threading.Event()

    def attacker():
        b = open_bus(f"hub:127.0.0.1:{hub}")
        f_in = schema()["ctl.f_in"][0]
        try:
            while not stop.is_set():
                m = b.recv(0.05)
                if m is not None and m.arbitration_id == CMD.frame_id:
                    seq = CMD.decode(m.data)["seq"]
                    b.send(can.Message(arbitration_id=CMD.frame_id, is_extended_id=False, data=CMD.encode(
                        {"opcode": 2, "seq": (seq + 1) & 15, "index": f_in, "exp10": 0, "mantissa": 0,
                         "host": default_host_node()})))
        finally:
            b.shutdown()
    try:
        time.sleep(0.5)
        clean = subprocess.run([*tool, str(tmp_path / "clean.csv"), "--bus", f"hub:127.0.0.1:{hub}"],
                               capture_output=True, text=True, timeout=120)
        assert clean.returncode == 0, clean.stderr
        th = threading.Thread(target=attacker, daemon=True)
        th.start()
        time.sleep(0.3)
        hit = subprocess.run([*tool, str(tmp_path / "hit.csv"), "--bus", f"hub:127.0.0.1:{hub}"],
                             capture_output=True, text=True, timeout=120)
        stop.set()
        th.join(timeout=5)
    finally:
        fw.terminate()
        fw.wait(timeout=10)
    assert hit.returncode == 0, hit.stderr
    values = lambda p: [line.split(",")[:3] for line in p.read_text().splitlines()]  # noqa: E731
    assert values(tmp_path / "hit.csv") == values(tmp_path / "clean.csv") and len(values(tmp_path / "clean.csv")) > 40


def test_drive_commands_forged_for_the_sync_are_reported_as_second_commands_and_fail_the_run(tmp_path, hub):
    # a node that reads the SYNC can compute a DRIVE_CMD's check: this one answers every SYNC for 0.2 s with the
    # controller's last command, racing it. Whoever comes first for a SYNC, the other is a second command for
    # it: reported as such (never "late", never blamed on the controller), and the run cannot pass
    import threading
    run, rep = realtime_run(tmp_path, hub, "grasp")
    bus = open_bus(f"hub:127.0.0.1:{hub}")
    sent = []

    def forge():
        last, t0 = None, time.monotonic()
        while time.monotonic() - t0 < 3.0 and len(sent) < 200:
            m = bus.recv(0.05)
            if m is None:
                continue
            if m.arbitration_id == DRIVE.frame_id:
                last = bytes(m.data)
            elif m.arbitration_id == 0x080 and last is not None and time.monotonic() - t0 > 1.2:
                c = m.data[0]
                raw = bytearray(last[:5])
                raw[4] = (raw[4] & 0x0F) | ((c & 0xF) << 4)
                bus.send(can.Message(arbitration_id=DRIVE.frame_id, is_extended_id=False,
                                     data=bytes(raw) + bytes([crc8(bytes([0x02, 0x00, c]) + bytes(raw))])))
                sent.append(c)
    th = threading.Thread(target=forge, daemon=True)
    th.start()
    try:
        out = run.communicate(timeout=60)[0]
    finally:
        th.join(timeout=5)
        bus.shutdown()
    r = json.loads(rep.read_text())
    assert len(sent) >= 100, len(sent)
    seconds = r["foreign_frames"].get("a second DRIVE_CMD for a SYNC whose command the drives took", 0)
    assert seconds >= 0.8 * len(sent), (seconds, len(sent), r["foreign_frames"])
    assert run.returncode == 1 and not r["passed"] and "answered by two DRIVE_CMDs" in out, out
    # not blamed on the controller: a late command is one of a cycle the controller missed (a loaded machine
    # misses some under --realtime), never one of the forged or the commands they came before
    assert r["stale_commands"] <= r["missed_cycles"], (r["stale_commands"], r["missed_cycles"])
