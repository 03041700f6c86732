"""./tandem can2lcm: a board's CAN traffic as Tandem LCM. Judged against the
HIL's own log of the same run: its TANDEM_CAN channel decoded here with the
DBC (cantools), cycle by cycle, must give the values can2lcm wrote."""
import signal
import subprocess
import sys

import cantools
import pytest

from conftest import ROOT, run_hil
from tandem_tools import lcmlog

DBC = cantools.database.load_file(str(ROOT / "firmware" / "proto" / "tandem.dbc"))
TOOL = [sys.executable, "-m", "tandem_tools", "can2lcm"]
M_PER_COUNT = 2.44140625e-6  # params.csv: model.enc_m_per_count


def cycles_of(frames):
    """[{message name: decoded signals}] per SYNC, from a log's TANDEM_CAN frames; a command goes with the SYNC
    its alive field names (the DBC: the low 4 bits of the counter), the last one or the one before"""
    out = []
    for f in frames:
        if f.id == 0x080:
            out.append({"SYNC": DBC.decode_message(f.id, bytes(f.data[:f.dlc]))})
        elif out and f.id in (0x181, 0x182, 0x190, 0x200):
            m = DBC.get_message_by_frame_id(f.id)
            sig = m.decode(bytes(f.data[:f.dlc]), decode_choices=False)
            home = out[-1]
            if (m.name == "DRIVE_CMD" and len(out) > 1 and sig["alive"] != out[-1]["SYNC"]["counter"] & 0xF
                    and sig["alive"] == out[-2]["SYNC"]["counter"] & 0xF and "DRIVE_CMD" not in out[-2]):
                home = out[-2]
            home[m.name] = sig
    return out


def assert_cycles_equal(bus, ref, late=0):
    """every cycle's values as the DBC gives them; up to `late` cycles (those whose command the HIL saw past its
    deadline) may have their command elsewhere in one view than in the other: both are observers of a real-time
    bus, and a command later than the next SYNC is placed by its alive field only one cycle back"""
    assert len(bus) == len(ref), (len(bus), len(ref))
    moved = 0
    for k, (b, r) in enumerate(zip(bus, ref)):
        assert b.counter == r["SYNC"]["counter"], k
        assert b.seen & 7 == 7 and {"SYNC", "DRIVE1_FB", "DRIVE2_FB", "SENSORS"} <= set(r), (k, b.seen)
        s = r["SENSORS"]
        assert (b.defl1, b.defl2, b.payload_pos) == (s["defl1"], s["defl2"], s["payload_pos"]), k
        c = r.get("DRIVE_CMD")
        if bool(b.seen & 8) != (c is not None) or (c is not None and (b.cmd_i1, b.cmd_i2, b.cmd_enable) != (
                c["current1"], c["current2"], c["enable1"] | c["enable2"] << 1)):
            moved += 1  # a command placed in another cycle by one view than by the other
        for i in (1, 2):
            fb = r[f"DRIVE{i}_FB"]
            assert getattr(b, f"enc{i}") == fb["enc_counts"] and getattr(b, f"i{i}") == fb["current"], (k, i)
            assert getattr(b, f"x{i}") == pytest.approx(fb["enc_counts"] * M_PER_COUNT, abs=1e-15), (k, i)
    assert moved <= late, (moved, late)


def test_a_capture_converts_to_one_bus_cycle_per_sync_with_the_values_the_dbc_gives(tmp_path):
    r = run_hil(tmp_path, "transport")
    assert r.rc == 0, r.out
    out = tmp_path / "bus.lcm"
    p = subprocess.run([*TOOL, "--capture", str(r.log), "--log", str(out)], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    hil, _ = lcmlog.read(r.log)
    bus, _ = lcmlog.read(out)
    assert_cycles_equal(bus["TANDEM_BUS"], cycles_of(hil["TANDEM_CAN"]))
    assert len(bus["TANDEM_BUS"]) == r.report["cycles"]  # every cycle the report counts
    # every frame, in order, with the direction the HIL logged (1: sent by the controller)
    key = [(f.id, bytes(f.data[:f.dlc]), f.dir) for f in hil["TANDEM_CAN"]]
    assert [(f.id, bytes(f.data[:f.dlc]), f.dir) for f in bus["TANDEM_CAN"]] == key
    # the controller's modes as events, at the heartbeat that first said them: those of the HIL's own events
    hil_modes = [e.text for e in hil["TANDEM_EVENT"] if e.kind == "mode"]
    assert [e.text for e in bus["TANDEM_EVENT"] if e.kind == "mode"] == hil_modes
    # and the bench picture is drawn from it
    p = subprocess.run([sys.executable, "-m", "tandem_tools", "log", "plot", str(out), "--out",
                        str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0 and (tmp_path / "bus.png").stat().st_size > 10000, p.stderr


def test_can2lcm_live_on_a_hub_run_gives_the_sensor_and_command_values_of_the_hil_log(tmp_path, hub):
    out = tmp_path / "bench.lcm"
    c2l = subprocess.Popen([*TOOL, "--bus", f"hub:127.0.0.1:{hub}", "--log", str(out), "--quiet"],
                           stderr=subprocess.PIPE, text=True)
    assert "listening" in c2l.stderr.readline()
    # real time, as a board runs: 5 frames a cycle at 1 kHz, which a Python listener keeps up with
    r = run_hil(tmp_path, "grasp", "--bus", f"hub:127.0.0.1:{hub}", "--realtime")
    c2l.send_signal(signal.SIGINT)
    err = c2l.communicate(timeout=30)[1]
    assert r.rc == 0, r.out
    assert c2l.returncode == 0, err
    hil, _ = lcmlog.read(r.log)
    bus, _ = lcmlog.read(out)
    # the cycles whose command the HIL saw late (past the cycle's 1 ms) bound how many may differ
    assert_cycles_equal(bus["TANDEM_BUS"], cycles_of(hil["TANDEM_CAN"]), late=r.report["lockstep"]["missed"])


def test_bad_input_is_refused_in_one_line(tmp_path):
    cut = tmp_path / "cut.log"
    cut.write_text("(0.000000) can0 080#00\n(0.000100) can0 190#0102030405060708\n(0.000200) can0 18")
    cases = [(["--capture", str(tmp_path / "none.log"), "--log", str(tmp_path / "o.lcm")], 2, "no file"),
             (["--capture", str(cut)], 2, "needs --log"),
             (["--capture", str(cut), "--log", "/dev/full/x.lcm"], 2, "cannot write"),
             (["--capture", str(cut), "--log", "/dev/full"], 2, "cannot write '/dev/full'"),
             (["--capture", str(cut), "--log", str(tmp_path / "o.lcm"), "--duration", "3"], 2, "live --bus"),
             # a bus that is not there, or that nobody answers on: the bus failed (3)
             (["--bus", "socketcan:nope0", "--log", str(tmp_path / "o.lcm")], 3, "cannot open socketcan:nope0"),
             (["--bus", "hub:127.0.0.1:1", "--log", str(tmp_path / "o.lcm")], 3, "nothing answers"),
             (["--bus", "nonsense", "--log", str(tmp_path / "o.lcm")], 2, "unknown bus"),
             (["--capture", str(cut), "--log", str(tmp_path / "cut.lcm")], 2, "is damaged")]
    for args, rc, words in cases:
        p = subprocess.run([*TOOL, *args], capture_output=True, text=True, timeout=60)
        assert p.returncode == rc and words in p.stderr and "Traceback" not in p.stderr, (args, p.returncode,
                                                                                          p.stderr)
    # the cut capture's readable part was still written
    assert len(lcmlog.read(tmp_path / "cut.lcm")[0]["TANDEM_CAN"]) == 2


def test_any_heartbeat_value_an_extended_and_an_error_frame_are_taken_as_the_dbc_and_can_say(tmp_path):
    # HB_CTRL's state and fault are bytes (0-255 in the DBC); an extended id 0x80 is not SYNC (Tandem's ids
    # are standard); an error frame is the bus's signalling, not traffic
    cap = tmp_path / "odd.log"
    cap.write_text("(0.000) vcan0 701#C8FF\n(0.001) vcan0 00000080#07\n(0.002) vcan0 20000080#0000000000000000\n"
                   "(0.003) vcan0 080#01\n")
    out = tmp_path / "odd.lcm"
    p = subprocess.run([*TOOL, "--capture", str(cap), "--log", str(out)], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    bus, _ = lcmlog.read(out)
    assert [(c.counter, c.mode, c.fault) for c in bus["TANDEM_BUS"]] == [(1, 200, 255)]
    assert [f.id for f in bus["TANDEM_CAN"]] == [0x701, 0x80, 0x080]  # the error frame left out
