"""A bus that one client cannot take over: a realtime transport on the hub
while another client (python-can, as any tool would) sends what the issue
found to break it before: a ctl.f_in = 0 write during the move, a MODE
RELEASE while the payload hangs on friction, 300 DRIVE_CMDs at +5 A. The
controller obeys HOST_CMDs only from its host node (ctl.host_node in the
frame's host byte), the drives only DRIVE_CMDs that pass their end-to-end
check (tandem_e2e.h); the HIL reports each frame no node of the run sent, and
the run passes. The same write from the host node is taken. Host commands,
replies and heartbeats carry a MAC (docs/protocol.md "Authenticated host
traffic"): a client without the bus key can read but not command, and a forged
reply or heartbeat is foreign, never taken."""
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


def attacked_run(tmp_path, hub, scenario, attack, gap=0.0):
    """a realtime run while another client sends what attack() yields, (seconds into the run, [frames]) at a
    time, gap seconds between frames; (its process, its report's path, its output) once it ended"""
    run, rep = realtime_run(tmp_path, hub, scenario)
    bus = open_bus(f"hub:127.0.0.1:{hub}")
    try:
        t0 = time.monotonic()
        for at, msgs in attack():
            time.sleep(max(0.0, at - (time.monotonic() - t0)))
            for m in msgs:
                bus.send(m)
                time.sleep(gap)
        out = run.communicate(timeout=60)[0]
    finally:
        bus.shutdown()
    return run, rep, out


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
    run, rep, out = attacked_run(tmp_path, hub, "transport", attack, gap=0.001)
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


def test_a_move_sent_as_the_host_node_without_the_key_is_refused_and_reported_and_moves_nothing(tmp_path, hub):
    # the host byte is a label anyone can write: a MOVE of 50 mm sent as host 16 (the default ctl.host_node)
    # during the grasp's hold, with a MAC frame made without the key (as a tool without one sends it). Before
    # the MAC it was obeyed; now the controller refuses it (NOT_AUTHENTICATED), the HIL reports the command
    # and the refusal it never asked for, and the payload stays where the grasp put it
    run, rep = realtime_run(tmp_path, hub, "grasp")
    bus = open_bus(f"hub:127.0.0.1:{hub}")
    MAC = DBC.get_message_by_name("HOST_CMD_MAC")
    try:
        time.sleep(1.3)
        bus.send(can.Message(arbitration_id=CMD.frame_id, is_extended_id=False, data=CMD.encode(
            {"opcode": 4, "seq": 9, "index": 0, "exp10": -3, "mantissa": 50, "host": default_host_node()})))
        bus.send(can.Message(arbitration_id=MAC.frame_id, is_extended_id=False,
                             data=MAC.encode({"fresh": 1000, "mac": 0x12345678})))
        out = run.communicate(timeout=60)[0]
    finally:
        bus.shutdown()
    r = json.loads(rep.read_text())
    assert run.returncode == 0 and r["passed"] and not r["payload_dropped"], out
    assert r["figures"]["payload_creep_m"] < 1e-3, r["figures"]  # a 50 mm move would show here
    assert r["foreign_frames"].get("a HOST_CMD from another host") == 2, r["foreign_frames"]  # the command, its MAC
    assert r["foreign_frames"].get("a HOST_REPLY to a command the HIL did not send") == 1, r["foreign_frames"]
    assert "obeyed" not in json.dumps(r["foreign_frames"])


def forged_heartbeat_fault():
    HB, MAC = DBC.get_message_by_name("HB_CTRL"), DBC.get_message_by_name("HB_CTRL_MAC")
    yield 1.4, [can.Message(arbitration_id=HB.frame_id, is_extended_id=False,
                            data=HB.encode({"state": 7, "fault": 1})),  # FAULT, PAYLOAD_LOST
                can.Message(arbitration_id=MAC.frame_id, is_extended_id=False,
                            data=MAC.encode({"fresh": 999999, "mac": 0xDEADBEEF}))]


def forged_refusal():
    REPLY, MAC = DBC.get_message_by_name("HOST_REPLY"), DBC.get_message_by_name("HOST_REPLY_MAC")
    # what the controller says when it refuses a move (REFUSED_FRICTION, then REFUSAL_AT), for the HIL's seq 1
    yield 0.8, [m for status in (18, 48) for m in (
        can.Message(arbitration_id=REPLY.frame_id, is_extended_id=False, data=REPLY.encode(
            {"opcode": 4, "seq": 1, "status": status, "index": 0, "exp10": -6, "mantissa": 1000})),
        can.Message(arbitration_id=MAC.frame_id, is_extended_id=False, data=MAC.encode({"fresh": 2, "mac": 7})))]


@pytest.mark.parametrize("attack,what", [(forged_heartbeat_fault, "a HB_CTRL whose MAC does not check"),
                                         (forged_refusal, "a HOST_REPLY whose MAC does not check")])
def test_a_forged_heartbeat_or_reply_is_foreign_and_changes_no_verdict(tmp_path, hub, attack, what):
    # before the MAC a forged FAULT failed a good run, and a forged refusal made transport "refused up front"
    run, rep, out = attacked_run(tmp_path, hub, "transport", attack)
    r = json.loads(rep.read_text())
    assert sum(v for k, v in r["foreign_frames"].items() if k.startswith(what)) >= 1, r["foreign_frames"]
    assert not r["refusals"] and r["final_mode"] != "FAULT", out
    assert "went to FAULT" not in out and "refused" not in out.split("foreign")[0], out


def test_a_tool_without_the_key_or_with_another_has_its_commands_refused_and_says_why(tmp_path, hub):
    fw = subprocess.Popen([str(BUILD / "firmware" / "tandem_fw_float"), "--bus", f"hub:127.0.0.1:{hub}"],
                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    tool = [str(BUILD.parent / ".venv" / "bin" / "python"), "-m", "tandem_tools", "params"]
    wrong = tmp_path / "wrong.key"
    wrong.write_text("00" * 16 + "\n")
    wrong.chmod(0o600)
    url = f"hub:127.0.0.1:{hub}"
    try:
        time.sleep(0.5)
        nokey = subprocess.run([*tool, "read", "--bus", url, "--key", str(tmp_path / "none.key")],
                               capture_output=True, text=True, timeout=60)
        assert nokey.returncode == 2 and nokey.stderr.strip() == f"params: no bus key at {tmp_path / 'none.key'}"
        env = {**__import__("os").environ, "TANDEM_KEY": str(tmp_path / "none.key")}  # none where tools look
        anon = subprocess.run([*tool, "read", "--bus", url], capture_output=True, text=True, timeout=60, env=env)
        assert anon.returncode != 0 and "there is no key at" in anon.stderr, anon.stderr
        other = subprocess.run([*tool, "read", "--bus", url, "--key", str(wrong)], capture_output=True, text=True,
                               timeout=60)
        assert other.returncode != 0 and f"the bus key {wrong} is not the controller's" in other.stderr, other.stderr
        good = subprocess.run([*tool, "read", "--bus", url], capture_output=True, text=True, timeout=60)
        assert good.returncode == 0 and "ctl.f_in,N,8," in good.stdout, good.stderr  # unchanged: params.csv's 8 N
    finally:
        fw.terminate()
        fw.wait(timeout=10)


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
