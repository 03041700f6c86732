"""The HIL against a controller it did not start (--controller external): the controller is a tandem_fw
process started by hand on a hub, as a flashed board would sit on a bus. Before the run the HIL finds it by
its heartbeat, reads its identity over UDS, writes the run's parameters over the bus and reads them back; then
lock-step gives the same DRIVE_CMD bytes and the same verdict as a run whose controller the HIL spawned (the
controller's state at its first SYNC is a function of its parameters alone). What cannot work is refused
(exit 4) with the reason and nothing written; a controller that dies mid-run breaks it (exit 3), and the
report says from which cycle."""
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import BUILD, HIL, ROOT, SCENARIOS, run_hil
from tandem_tools import controller as ctlbus
from tandem_tools import lcmlog

sys.path.insert(0, str(ROOT / "firmware" / "params"))
import gen_params  # noqa: E402  (the schema's hash, as the firmware's table is generated with it)

KINDS = sorted(p.stem for p in SCENARIOS.glob("*.scn"))


def controller(port, numeric="float", exe=None):
    """a controller node started by hand on the hub (its own random session, the test key)"""
    exe = exe or BUILD / "firmware" / f"tandem_fw_{numeric}"
    return subprocess.Popen([str(exe), "--bus", f"hub:127.0.0.1:{port}"], stderr=subprocess.PIPE, text=True)


def stop(p):
    p.terminate()
    try:
        p.wait(timeout=10)
    except subprocess.TimeoutExpired:
        p.kill()


def drive_commands(log):
    """every DRIVE_CMD's bytes on the bus, in order"""
    return [bytes(f.data[:f.dlc]) for f in lcmlog.read(log)[0]["TANDEM_CAN"] if f.id == 0x200]


@pytest.mark.parametrize("kind", KINDS)
def test_an_external_controller_gets_the_verdict_and_drive_commands_of_a_spawned_one(tmp_path, hub, kind):
    spawned = run_hil(tmp_path, kind, "--bus", "hub", name="spawned")
    fw = controller(hub)
    try:
        ext = run_hil(tmp_path, kind, "--controller", "external", "--bus", f"hub:127.0.0.1:{hub}", name="external")
    finally:
        stop(fw)
    assert spawned.rc == 0, spawned.out
    assert ext.rc == spawned.rc, ext.out
    assert ext.report["passed"] == spawned.report["passed"]
    assert ext.report["figures"] == spawned.report["figures"]
    assert ext.report["controller"]["kind"] == "external" and ext.report["controller"]["build"] == "CTLF"
    a, b = drive_commands(spawned.log), drive_commands(ext.log)
    assert len(a) == spawned.report["cycles"] and a == b


def test_a_fixed_point_controller_says_its_build_and_commands_as_the_spawned_fixed_one(tmp_path, hub):
    spawned = run_hil(tmp_path, "step-force", "--bus", "hub", "--numeric", "fixed", name="spawned")
    fw = controller(hub, "fixed")
    try:
        ext = run_hil(tmp_path, "step-force", "--controller", "external", "--bus", f"hub:127.0.0.1:{hub}",
                      name="external")
    finally:
        stop(fw)
    assert spawned.rc == ext.rc == 0, ext.out
    assert ext.report["numeric"] == "fixed" and ext.report["controller"]["build"] == "CTLX"
    assert drive_commands(spawned.log) == drive_commands(ext.log)


def read_all(port):
    """every ctl.*/model.* value the controller holds, read over the bus by the tools' own client"""
    c = ctlbus.Controller(f"hub:127.0.0.1:{port}")
    try:
        return {name: c.read(idx) for name, (idx, _) in ctlbus.schema().items()}
    finally:
        c.close()


def test_a_controller_built_from_another_schema_is_refused_with_both_hashes_and_nothing_written(tmp_path, hub):
    # a real second build whose params.csv gives ctl.f_in another range: the same indices, other limits
    alt_csv = tmp_path / "params.csv"
    text = (ROOT / "firmware" / "params" / "params.csv").read_text()
    assert "\nctl.f_in,N,8,0,50," in text
    alt_csv.write_text(text.replace("\nctl.f_in,N,8,0,50,", "\nctl.f_in,N,8,0.05,50,"))
    cache = {k: v for k, v in (line.split("=", 1) for line in (BUILD / "CMakeCache.txt").read_text().splitlines()
                               if line.split(":")[0] in ("TANDEM_PYTHON", "TANDEM_VENV", "lcm_DIR"))}
    alt = tmp_path / "build"
    subprocess.run(["cmake", "-S", str(ROOT), "-B", str(alt), "-G", "Ninja", f"-DTANDEM_PARAMS_CSV={alt_csv}",
                    *(f"-D{k.split(':')[0]}={v}" for k, v in cache.items())], check=True, capture_output=True)
    subprocess.run(["ninja", "-C", str(alt), "firmware/tandem_fw_float"], check=True, capture_output=True)
    theirs = gen_params.schema_hash(gen_params.load(alt_csv))
    ours = gen_params.schema_hash(gen_params.load(ROOT / "firmware" / "params" / "params.csv"))
    assert theirs != ours
    fw = controller(hub, exe=alt / "firmware" / "tandem_fw_float")
    try:
        before = read_all(hub)
        r = run_hil(tmp_path, "transport", "--controller", "external", "--bus", f"hub:127.0.0.1:{hub}",
                    "--set", "ctl.f_in=6", "--set", "ctl.kvmd=21")
        after = read_all(hub)
    finally:
        stop(fw)
    assert r.rc == 4, r.out
    assert f"{theirs:08X}" in r.out and f"{ours:08X}" in r.out and "nothing written" in r.out
    assert r.report["refused"] and r.report["cycles"] == 0
    assert after == before and before["ctl.f_in"] == 8


def test_a_controller_not_idle_is_refused_naming_its_mode(tmp_path, hub):
    fw = controller(hub)
    try:
        first = run_hil(tmp_path, "grasp", "--controller", "external", "--bus", f"hub:127.0.0.1:{hub}", name="first")
        again = run_hil(tmp_path, "grasp", "--controller", "external", "--bus", f"hub:127.0.0.1:{hub}", name="again")
    finally:
        stop(fw)
    assert first.rc == 0, first.out
    assert first.report["final_mode"] != "IDLE"
    assert again.rc == 4 and f"is in {first.report['final_mode']}, not IDLE" in again.out


def test_no_controller_on_the_bus_is_refused(tmp_path, hub):
    t0 = time.monotonic()
    r = run_hil(tmp_path, "transport", "--controller", "external", "--bus", f"hub:127.0.0.1:{hub}")
    assert r.rc == 4 and "no controller on bus" in r.out and "no heartbeat" in r.out
    assert time.monotonic() - t0 < 60  # it looked for 3 s, then said so


def test_external_wants_a_bus_that_is_there_and_kills_no_one(tmp_path):
    r = run_hil(tmp_path, "transport", "--controller", "external", "--bus", "hub")
    assert r.rc == 2 and "hub:HOST:PORT or socketcan:IF" in r.out
    r = run_hil(tmp_path, "transport", "--controller", "external", "--bus", "hub:127.0.0.1:9",
                "--set", "scenario.kill_at=1")
    assert r.rc == 2 and "kill_at" in r.out


def test_a_controller_killed_mid_run_breaks_it_and_the_report_says_from_when(tmp_path, hub):
    fw = controller(hub)
    rep = tmp_path / "r.json"
    p = subprocess.Popen([str(HIL), "run", str(SCENARIOS / "transport.scn"), "--controller", "external", "--bus",
                          f"hub:127.0.0.1:{hub}", "--report", str(rep)], stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True)
    try:
        for line in p.stdout:  # killed once it holds the payload: mid-run
            if "controller mode HOLD" in line:
                fw.send_signal(signal.SIGKILL)
                break
        out = p.communicate(timeout=120)[0]
    finally:
        fw.kill()
        p.kill()
    assert p.returncode == 3, out
    j = json.loads(rep.read_text())
    silent = j["controller"]["silent_from_cycle"]
    assert 0 < silent < j["cycles"] and not j["passed"]
    assert f"no command from cycle {silent}" in out and "stopped answering" in out


def test_in_real_time_an_external_controller_passes_and_the_report_carries_the_timing(tmp_path, hub):
    # the controller is a board on its own clock here: a process under the real-time class where permitted
    # (a board has a CPU of its own; this one shares two cores), the HIL the SYNC master on the wall clock
    fifo = ["chrt", "-f", "30"] if subprocess.run(["chrt", "-f", "30", "true"]).returncode == 0 else []
    fw = subprocess.Popen([*fifo, str(BUILD / "firmware" / "tandem_fw_float"), "--bus", f"hub:127.0.0.1:{hub}"])
    try:
        r = run_hil(tmp_path, "step-force", "--controller", "external", "--bus", f"hub:127.0.0.1:{hub}",
                    "--realtime")
    finally:
        stop(fw)
    assert r.rc == 0, r.out
    t, n = r.report["timing"], r.report["cycles"]
    for name, count in (("sync_jitter_us", n - 1), ("sync_late_us", n), ("step_us", n)):
        assert t[name]["n"] == count, (name, t[name])
    q = t["command_latency_us"]
    assert n - r.report["missed_cycles"] - 1 <= q["n"] <= n
    # a passing run in real time: the typical command came inside its 1 ms period, and the typical SYNC went
    # out within a period of its schedule (each a figure of the period, not of this machine)
    assert 0 < q["p50"] < 1000 and 0 <= t["sync_jitter_us"]["p50"] < 1000 and t["step_us"]["p50"] < 1000, t
    assert 0 <= t["overruns"] < n and t["cycles"] == n and t["scheduling"]
    assert "timing  SYNC jitter" in r.out and "us (p50/p99/max)" in r.out


def test_a_controller_without_a_key_or_with_another_is_refused_with_the_reason(tmp_path, hub):
    url = f"hub:127.0.0.1:{hub}"
    other = tmp_path / "other.key"
    other.write_text(os.urandom(16).hex() + "\n")
    other.chmod(0o600)
    for args, said in ((["--no-key"], "has no bus key"), (["--key", str(other)], "checks under the run's key")):
        fw = subprocess.Popen([str(BUILD / "firmware" / "tandem_fw_float"), "--bus", url, *args])
        try:
            r = run_hil(tmp_path, "transport", "--controller", "external", "--bus", url, name=args[0][2:])
        finally:
            stop(fw)
        assert r.rc == 4 and said in r.out and r.report["refused"], r.out


def test_a_controller_that_obeys_another_host_node_is_refused(tmp_path, hub):
    url = f"hub:127.0.0.1:{hub}"
    params = tmp_path / "fw.params"
    params.write_text("ctl.host_node 17\n")  # who may command comes with the controller's start
    fw = subprocess.Popen([str(BUILD / "firmware" / "tandem_fw_float"), "--bus", url, "--params", str(params)])
    try:
        r = run_hil(tmp_path, "transport", "--controller", "external", "--bus", url)
    finally:
        stop(fw)
    assert r.rc == 4 and "does not obey host node 16" in r.out, r.out


def test_no_two_pre_flights_send_the_same_requests_so_a_recording_cannot_answer_one(tmp_path, hub):
    # a recording of an earlier pre-flight's answers matches a new one only where the new one asks the same:
    # each starts its sequence numbers and freshness at random, so its first request and MAC frame differ
    import can
    url = f"hub:127.0.0.1:{hub}"
    firsts = []
    for k in range(2):
        fw = controller(hub)
        spy = can.Bus(interface="socketcand", host="127.0.0.1", port=hub, channel="can0")
        try:
            r = run_hil(tmp_path, "grasp", "--controller", "external", "--bus", url, name=f"r{k}")
            frames = []
            while (m := spy.recv(0.5)) is not None:
                frames.append(m)
        finally:
            spy.shutdown()
            stop(fw)
        assert r.rc == 0, r.out
        cmd = next(i for i, m in enumerate(frames) if m.arbitration_id == 0x600)
        assert frames[cmd + 1].arbitration_id == 0x601
        firsts.append((bytes(frames[cmd].data), bytes(frames[cmd + 1].data)))
    assert firsts[0][1] != firsts[1][1]  # the MAC frames (freshness and MAC) differ
