"""Tier 3: the SocketCAN path. Natively where the kernel has vcan, otherwise
inside a throwaway qemu guest (./tandem vcan-vm), as one boot for all checks."""
import json
import os
import shutil
import socket
import subprocess
import sys
import time

import can
import cantools
import pytest

from calib import NOMINAL, TRUTH, bound, calibrate, sets, truth_values
from conftest import BUILD, HIL, ROOT, build_target, run_hil
from flashcheck import committed, payload_share
from tandem_tools import lcmlog

DBC = ROOT / "firmware" / "proto" / "tandem.dbc"
SEED = 5
SCENARIOS = ["transport", "step-force", "drop"]


def kernel_has_vcan():
    try:
        s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
        s.close()
    except (AttributeError, OSError):
        return False
    return subprocess.run(["ip", "link", "show", "vcan0"], capture_output=True).returncode == 0


def test_vcan_up_here_says_the_kernel_lacks_vcan_and_points_to_the_vm():
    if kernel_has_vcan():
        pytest.skip("this kernel has vcan: the VM path is not needed here")
    p = subprocess.run([sys.executable, "-m", "tandem_tools", "vcan", "up", "vcan0"], capture_output=True, text=True,
                       timeout=60)
    assert p.returncode == 4  # refused: it cannot be done on this machine, and the reason is given
    assert "lacks vcan" in p.stderr and "vcan-vm" in p.stderr


def progress(request, text):
    """A line on the terminal now (pytest captures the test's own output)."""
    with request.config.pluginmanager.getplugin("capturemanager").global_and_fixture_disabled():
        print(f"\ntandem: {text}", file=sys.stderr, flush=True)


@pytest.fixture(scope="module")
def guest_runs(request):
    """Run the scenarios over socketcan:vcan0 once (in the VM unless the kernel has vcan)."""
    out = BUILD / "vmtest"
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    script = ROOT / "tests" / "vm" / "guest_suite.sh"
    (out / "identify.args").write_text(" ".join(sets(TRUTH) + sets(NOMINAL)) + "\n")
    # the board image the guest flashes onto its host bootloader
    build_target("g474")
    t0 = time.monotonic()
    if kernel_has_vcan():
        p = subprocess.run(["sh", str(script), str(out), str(SEED)], capture_output=True, text=True, timeout=900)
        where = "native"
    else:
        progress(request, "booting the vcan VM (Debian's kernel under qemu, TCG) for the SocketCAN runs, about 2 min")
        if not shutil.which("qemu-system-x86_64"):
            pytest.fail("qemu-system-x86_64 is missing: ./tandem installs qemu-system-x86")
        p = subprocess.run([sys.executable, "-m", "tandem_tools", "vcan-vm", "--work", str(out), "--timeout", "600", "--",
                            "sh", str(script), str(out), str(SEED)], capture_output=True, text=True, timeout=2000,
                           cwd=str(ROOT))
        where = "vm"
    took = time.monotonic() - t0
    progress(request, f"SocketCAN runs ({where}) took {took:.1f} s")
    (out / "timing.txt").write_text(f"{where} {took:.1f}\n")
    assert p.returncode == 0, p.stdout + p.stderr
    return out, where


def test_inside_the_guest_vcan_up_succeeds(guest_runs):
    out, where = guest_runs
    assert (out / "vcan_up.rc").read_text().strip() == "0", (out / "vcan_up.txt").read_text()
    assert "vcan0 is up" in (out / "vcan_up.txt").read_text()


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_scenarios_over_vcan_match_the_hub_figures_and_logs(guest_runs, tmp_path, scenario):
    out, _ = guest_runs
    assert (out / f"{scenario}.rc").read_text().strip() == "0", (out / f"{scenario}.out").read_text()
    vm = json.loads((out / f"{scenario}.json").read_text())
    assert vm["bus"] == "socketcan:vcan0" and vm["passed"]
    hub = run_hil(tmp_path, scenario, "--bus", "hub", "--seed", str(SEED), name=scenario)
    assert hub.rc == 0
    for k, v in hub.figures.items():
        if isinstance(v, float) and v != 0:
            assert vm["figures"][k] == pytest.approx(v, rel=0.01), k
    # lock-step: the same seed gives the same log, whatever the transport
    assert (out / f"{scenario}.lcm").read_bytes() == hub.log.read_bytes()


def test_an_external_controller_on_vcan0_gets_the_spawned_runs_figures_and_drive_commands(guest_runs):
    # tandem_fw_float started by the guest suite, not by the HIL: found on vcan0 by its heartbeat, its
    # parameters written over the bus; the spawned step-force run of the same seed is the reference
    out, _ = guest_runs
    assert (out / "external.rc").read_text().strip() == "0", (out / "external.out").read_text()
    ext, spawned = (json.loads((out / f"{n}.json").read_text()) for n in ("external", "step-force"))
    assert ext["controller"]["kind"] == "external" and ext["figures"] == spawned["figures"]
    cmds = [[bytes(f.data[:f.dlc]) for f in lcmlog.read(out / f"{n}.lcm")[0]["TANDEM_CAN"] if f.id == 0x200]
            for n in ("external", "step-force")]
    assert len(cmds[0]) == spawned["cycles"] and cmds[0] == cmds[1]


def test_a_real_time_run_on_vcan0_reports_its_cycles_timing(guest_runs, request):
    # measured, not judged by the clock: the guest is emulated (TCG), its run may miss deadlines; the report
    # carries the timing whatever the verdict, and the figures go to the terminal for BENCHMARKS.md
    out, where = guest_runs
    rep = json.loads((out / "realtime.json").read_text())
    t = rep["timing"]
    assert t["cycles"] == rep["cycles"] > 0 and t["sync_jitter_us"]["n"] == rep["cycles"] - 1
    progress(request, f"real time on vcan0 ({where}): SYNC jitter p50/p99 {t['sync_jitter_us']['p50']:.0f}/"
                      f"{t['sync_jitter_us']['p99']:.0f} us, command latency p50/p99 "
                      f"{t['command_latency_us']['p50']:.0f}/{t['command_latency_us']['p99']:.0f} us, "
                      f"{t['overruns']} of {t['cycles']} cycles overran, {rep['missed_cycles']} missed "
                      f"({t['scheduling']}); exit {(out / 'realtime.rc').read_text().strip()}")


def test_a_candump_capture_decodes_to_the_signals_the_lcm_log_holds(guest_runs):
    out, _ = guest_runs
    db = cantools.database.load_file(str(DBC))
    cap = [m for m in can.LogReader(str(out / "transport.candump.log"))]
    from tandem_tools import lcmlog
    msgs, _ = lcmlog.read(out / "transport.lcm")
    logged = {d: [(f.id, bytes(f.data[:f.dlc])) for f in msgs["TANDEM_CAN"] if f.dir == d] for d in (0, 1)}
    captured = [(m.arbitration_id, bytes(m.data)) for m in cap]
    # on the bus the controller's frames interleave with the plant's within a cycle;
    # each side's frames are all there, in the order the HIL logged them
    controller_ids = {0x200, 0x300, 0x580, 0x581, 0x701, 0x709}  # with the reply's and heartbeat's MAC frames
    plant = [c for c in captured if c[0] not in controller_ids]
    ctrl = [c for c in captured if c[0] in controller_ids]
    start = plant.index(logged[0][0])
    assert plant[start:start + len(logged[0])] == logged[0]
    cstart = ctrl.index(logged[1][0])
    assert ctrl[cstart:cstart + len(logged[1])] == logged[1]
    # and decoded with the DBC, the captured commands are the currents the controller
    # logged on TANDEM_CTL for the same cycles (u_i = current_i * k_t / r)
    force_per_amp = 0.05 / (0.01 / (2 * 3.141592653589793))
    cmds = [db.decode_message(fid, data) for fid, data in ctrl[cstart:] if fid == 0x200]
    states = msgs["TANDEM_CTL"]
    assert len(cmds) >= len(states)
    for c, s in zip(cmds, states):
        assert c["current1"] == pytest.approx(s.u1 / force_per_amp, abs=6e-4)
        assert c["current2"] == pytest.approx(s.u2 / force_per_amp, abs=6e-4)


def test_a_candump_capture_of_an_identify_run_on_vcan0_calibrates_the_testbed(guest_runs):
    """The calibration reads the capture only (no LCM log was written in the
    guest); the truth is the testbed the run was set to, off nominal."""
    out, _ = guest_runs
    assert (out / "identify.rc").read_text().strip() == "0", (out / "identify.out").read_text()
    assert not list(out.glob("identify*.lcm"))
    p, j = calibrate(out / "identify.candump.log", "--init", str(ROOT / "firmware" / "params" / "params.csv"))
    assert p.returncode == 0, p.stdout + p.stderr
    for k, t in truth_values().items():
        e = j["parameters"][k]
        assert e["value"] == pytest.approx(t, rel=bound(k)), (k, e, t)


def test_replaying_the_capture_into_the_firmware_reproduces_its_commands_bit_for_bit(guest_runs):
    out, _ = guest_runs
    p = subprocess.run([str(HIL), "replay", str(out / "transport.lcm"), "--candump",
                        str(out / "transport.candump.log"), "--numeric", "float"], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr
    assert " 0 command frames" not in p.stdout


def test_python_can_logger_records_from_vcan0(guest_runs):
    out, _ = guest_runs
    frames = list(can.LogReader(str(out / "pycan.log")))
    ids = {m.arbitration_id for m in frames}
    assert {0x080, 0x181, 0x182, 0x190, 0x200} <= ids
    grasp = json.loads((out / "grasp.json").read_text())
    assert sum(1 for m in frames if m.arbitration_id == 0x080) >= 0.9 * grasp["cycles"]


def test_canplayer_replay_into_a_firmware_process_gives_the_same_commands(guest_runs):
    out, _ = guest_runs
    assert (out / "canplayer.rc").read_text().strip() == "0"
    orig = [bytes(m.data) for m in can.LogReader(str(out / "transport.candump.log")) if m.arbitration_id == 0x200]
    again = [bytes(m.data) for m in can.LogReader(str(out / "replay.cmds.log")) if m.arbitration_id == 0x200]
    assert len(orig) > 2000
    assert again == orig


def flash_case(out, name):
    rc = int((out / f"flash_{name}.rc").read_text())
    res = json.loads((out / f"flash_{name}.json").read_text())
    return rc, res, (out / f"flash_{name}.out").read_text()


def test_on_vcan0_a_good_image_flashes_verifies_and_boots_at_over_70_percent_of_the_bus_payload_limit(guest_runs):
    out, _ = guest_runs
    rc, res, said = flash_case(out, "good")
    assert rc == 0 and res["after_reset"] == "application CTLX", said
    kernel = (out / "isotp.rc").read_text().strip() == "0"
    assert res["transport"] == ("the kernel's ISO-TP socket" if kernel else "can-isotp (Python)")
    # what went over vcan0, both ways, from candump's capture: classic frames at their worst-case stuffing
    frames = [m for m in can.LogReader(str(out / "flash.candump.log")) if m.arbitration_id in (0x7E0, 0x7E8)]
    assert len(frames) > res["bytes"] / 8
    assert payload_share(res["bytes"], [len(m.data) for m in frames]) >= 0.70
    img = (ROOT / "build-g474-float" / "tandem_fw_g474.bin").read_bytes()
    assert res["bytes"] == len(img)


def test_on_vcan0_a_lossy_bus_flashes_by_sending_again_or_fails_in_one_line_within_the_deadline(guest_runs):
    # the kernel's ISO-TP socket (where the guest has it) on a bus the bootloader loses frames of, both ways
    out, _ = guest_runs
    rc, res, said = flash_case(out, "lossy")
    assert rc == 0 and res["after_reset"] == "application CTLX", said
    assert res["requests_resent"] >= 1 and "Traceback" not in said, said
    rc, res, said = flash_case(out, "lossier")
    assert rc == 1 and "Traceback" not in said and res["message"] in said.strip().splitlines()[-1], said
    assert res["took_s"] <= 15 + 5, said  # its deadline, from where it counts (and the timer's signal handled)
    # and the whole command, Python's start under qemu's emulation on a loaded host included: no hang
    assert int((out / "flash_lossier.seconds").read_text()) <= 15 + 120, said


def test_on_vcan0_a_bit_flip_a_cut_off_transfer_and_a_power_cut_leave_the_target_flashable(guest_runs):
    out, _ = guest_runs
    img = (ROOT / "build-g474-float" / "tandem_fw_g474.bin").read_bytes()
    for bad, after in (("flip", "boot_after_flip"), ("cut", "boot_after_cut"), ("power_cut", "boot_after_power_cut")):
        rc, _, said = flash_case(out, bad)
        assert rc == 1, (bad, said)
        assert "no application" in (out / f"{after}.log").read_text(), bad  # the power back: the bootloader runs
        rc, res, said = flash_case(out, f"good_after_{bad}")
        assert rc == 0 and res["after_reset"] == "application CTLX", (bad, said)
    assert "does not match its CRC" in flash_case(out, "flip")[2]
    assert committed((out / "flash.bin").read_bytes(), img)
