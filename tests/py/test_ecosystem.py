"""python-can's and cantools' own tools on Tandem's hub, with the firmware and
the HIL as separate processes on it (the same tools work on vcan0; the VM
suite covers candump there)."""
import re
import signal
import subprocess
import sys
import time

import can
import cantools

from conftest import ROOT, run_hil

DBC = ROOT / "firmware" / "proto" / "tandem.dbc"


def test_can_logger_records_a_run_from_the_hub_and_tandem_decodes_it(tmp_path, hub):
    logfile = tmp_path / "run.log"
    logger = subprocess.Popen([sys.executable, "-m", "can.logger", "-i", "socketcand", "-c", "can0",
                               "--bus-kwargs", "host=127.0.0.1", f"port={hub}", "-f", str(logfile)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(1.5)  # let it connect
    r = run_hil(tmp_path, "grasp", "--bus", f"hub:127.0.0.1:{hub}")
    time.sleep(1.0)
    logger.terminate()
    logger.wait(timeout=10)
    assert r.rc == 0, r.out
    frames = list(can.LogReader(str(logfile)))
    ids = {m.arbitration_id for m in frames}
    assert {0x080, 0x181, 0x182, 0x190, 0x200, 0x701} <= ids
    for fid in (0x080, 0x181, 0x182, 0x190, 0x200):
        # a listener that falls behind may lose frames at the hub, never stall the run
        assert sum(1 for m in frames if m.arbitration_id == fid) >= 0.9 * r.report["cycles"], hex(fid)
    sensors = next(m for m in frames if m.arbitration_id == 0x190)
    assert set(cantools.database.load_file(str(DBC)).decode_message(0x190, sensors.data)) == {
        "defl1", "defl2", "payload_pos", "payload_present", "defl_ok", "pos_ok", "alive"}
    # ./tandem can decode reads python-can's log with the DBC
    p = subprocess.run([sys.executable, "-m", "tandem_tools", "can", "decode", str(logfile)],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert "DRIVE_CMD" in p.stdout and "current1=" in p.stdout and "SENSORS" in p.stdout


def test_can_monitor_shows_decoded_live_signals(tmp_path, hub):
    # the monitor runs until the run is over (then Ctrl-C), not for a fixed time: on a busy machine the run's
    # start can take seconds; it is on the bus once it prints its first once-a-second block ("--")
    mon = subprocess.Popen([sys.executable, "-m", "tandem_tools", "can", "monitor", "--bus",
                            f"hub:127.0.0.1:{hub}", "--duration", "120"], stdout=subprocess.PIPE, text=True)
    first = mon.stdout.readline()
    assert first.strip() == "--", first
    r = run_hil(tmp_path, "grasp", "--bus", f"hub:127.0.0.1:{hub}", "--realtime")
    time.sleep(1.5)  # its last block
    mon.send_signal(signal.SIGINT)
    out, _ = mon.communicate(timeout=60)
    assert r.rc == 0
    assert re.search(r"DRIVE_CMD\s+\d+\s+current1=", out), out[-2000:]
    assert "HB_CTRL" in out


def test_can_viewer_and_cantools_monitor_show_a_run_on_the_hub(tmp_path, hub):
    """The curses tools run in tmux panes (a terminal, as a person would use them)."""
    import shutil
    if not shutil.which("tmux"):
        import pytest
        pytest.fail("tmux is missing (./tandem installs it)")
    sock = str(tmp_path / "tmux.sock")
    try:
        kw = ["--bus-kwargs", "host=127.0.0.1", f"port={hub}"]
        dbc = str(ROOT / "firmware" / "proto" / "tandem.dbc")
        mon = " ".join([sys.executable, "-m", "cantools", "monitor", dbc, "-i", "socketcand", "-c", "can0", *kw])
        view = " ".join([sys.executable, "-m", "can.viewer", "-i", "socketcand", "-c", "can0", *kw])
        for name, cmd in (("mon", mon), ("view", view)):
            # a tall terminal: cantools monitor lists every signal of every message
            subprocess.run(["tmux", "-S", sock, "new-session", "-d", "-s", name, "-x", "200", "-y", "100",
                            f"stty rows 100 cols 200; {cmd} 2>/dev/null; sleep 60"], check=True)
        def screens():
            return {n: subprocess.run(["tmux", "-S", sock, "capture-pane", "-p", "-t", n], capture_output=True,
                                      text=True).stdout for n in ("mon", "view")}

        def until(ok, seconds=60):  # what a person waits for, by what is on the screen, not by a fixed sleep
            t_end = time.monotonic() + seconds
            while not ok(screens()) and time.monotonic() < t_end:
                time.sleep(0.2)
            return screens()
        # both tools up (cantools counts what it received, can.viewer draws its header) before the run
        until(lambda sc: "Received:" in sc["mon"] and "Count" in sc["view"])
        r = run_hil(tmp_path, "grasp", "--bus", f"hub:127.0.0.1:{hub}", "--realtime")
        screens = until(lambda sc: "0x190" in sc["view"] and re.search(r"Received: \d{4,}", sc["mon"]), 30)
        assert r.rc == 0
        assert "DRIVE_CMD(" in screens["mon"] and "current1:" in screens["mon"], screens["mon"]
        # every frame on the bus decoded with the DBC, none discarded
        assert re.search(r"Received: \d{4,}, Discarded: 0, Errors: 0", screens["mon"]), screens["mon"]
        assert "0x200" in screens["view"] and "0x190" in screens["view"], screens["view"]
    finally:
        subprocess.run(["tmux", "-S", sock, "kill-server"], capture_output=True)
