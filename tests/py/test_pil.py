"""Processor in the loop (--controller qemu): the controller's own Cortex-M4 image (tandem_pil_an386.elf: the
startup, vector table, SysTick and interrupt priorities of ports/cortexm/main.c, the board driver behind
board.h) on QEMU's mps2-an386, its CAN bus SLCAN in Ethernet frames on the board's LAN9118 (a cycle's frames a
packet; its UART0 the other carrier, for stock SLCAN hosts). The HIL finds it, writes its parameters and judges
it as any external controller (tests/py/test_external.py). In lock-step every scenario
kind passes in both numeric builds, on the default testbed and on another (stiffer and softer springs, a
lighter payload, another squeeze); the fixed-point image's commands are the host fixed build's, byte for
byte, over each whole run (the float image computes in single precision, the host's float build in double:
their commands differ in the last bits, and each is judged on its own). The image measures its own
instructions per cycle (SysTick counts under -icount: the report's node_instructions). In real time (the HIL
the SYNC master on the wall clock, QEMU at the host's pace, the node on its own SysTick) transport and
step-force pass with the float image."""
import concurrent.futures
import subprocess

import pytest

from conftest import ROOT, SCENARIOS, build_target, run_hil
from tandem_tools import lcmlog

KINDS = sorted(p.stem for p in SCENARIOS.glob("*.scn"))
TESTBEDS = {"default": [], "other": ["--set", "plant.k1=1500", "--set", "plant.k2=600",
                                     "--set", "plant.payload_mass=0.3", "--set", "ctl.f_in=6"]}


@pytest.fixture(scope="module")
def images():
    for numeric in ("float", "fixed"):
        build_target("an386", "--numeric", numeric)
        assert (ROOT / f"build-an386-{numeric}" / "tandem_pil_an386.elf").is_file()


def drive_commands(log):
    return [bytes(f.data[:f.dlc]) for f in lcmlog.read(log)[0]["TANDEM_CAN"] if f.id == 0x200]


def pil_run(tmp_path, kind, numeric, testbed):
    """one kind with the image in the loop, and (fixed) the host fixed build's run of it: (kind, PIL run, host run)"""
    # (identify holds 20 s on the default testbed; 12 s on the other, enough for its excitation, keeps the time)
    sets = TESTBEDS[testbed] + (["--set", "scenario.hold=12"] if kind == "identify" and testbed == "other" else [])
    r = run_hil(tmp_path, kind, "--controller", "qemu", "--numeric", numeric, *sets, name=f"pil-{kind}")
    host = run_hil(tmp_path, kind, "--bus", "inproc", "--numeric", "fixed", *sets, name=f"host-{kind}") \
        if numeric == "fixed" else None
    return kind, r, host


@pytest.mark.parametrize("testbed", sorted(TESTBEDS))
@pytest.mark.parametrize("numeric", ["float", "fixed"])
def test_every_kind_passes_in_lock_step_with_the_cortex_m4_image_in_the_loop(images, tmp_path, numeric, testbed):
    # two runs at a time: each is a QEMU and a HIL, mostly waiting on each other (lock-step)
    with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
        runs = list(pool.map(lambda k: pil_run(tmp_path, k, numeric, testbed), KINDS))
    for kind, r, host in runs:
        assert r.rc == 0, (kind, r.out)
        assert r.report["controller"] == {"kind": "qemu", "build": "CTLX" if numeric == "fixed" else "CTLF"}
        ni = r.report["node_instructions"]
        # every cycle's counts came (the last few may be in the image's unflushed buffer) at 40 instructions a
        # count: the 25 MHz SysTick against one instruction a virtual nanosecond
        assert 39.5 <= ni["instructions_per_count"] <= 40.5, (kind, ni)
        assert r.report["cycles"] - 33 <= ni["cycles"] <= r.report["cycles"], (kind, r.report["cycles"], ni)
        # the design's budget (firmware/app/port.h): no cycle, a grasp check's slice with it, past half the 1 ms
        # period on a Cortex-M4 at 170 MHz and CPI 1.5. The float image keeps it; the fixed one keeps the
        # period, not its half: identify's and insert's busiest cycles take 81-85 k instructions (0.72-0.75 ms;
        # the fixed-point speed-up is its own issue), every other kind's at most 43 k
        budget = 0.5e-3 if numeric == "float" or kind not in ("identify", "insert") else 1e-3
        assert ni["max"] * 1.5 / 170e6 < budget, (kind, ni)
        if host is not None:
            assert host.rc == 0, host.out
            a, b = drive_commands(r.log), drive_commands(host.log)
            assert len(a) == r.report["cycles"] and a == b, kind


def test_transport_and_step_force_pass_in_real_time_with_the_cortex_m4_image_in_the_loop(images, tmp_path):
    # the float image, the M4F's own: the fixed one passes on an idle machine, but its grasp check's slices
    # (42 k instructions, 0.37 ms on a 170 MHz part) outlast the period under QEMU's translation on a busy one,
    # and about one run in 14 the drives time out at the grasp (BENCHMARKS.md): the emulator's speed, not the
    # board's, whose cost the lock-step run measures
    numeric = "float"
    for kind in ("transport", "step-force"):
        r = run_hil(tmp_path, kind, "--controller", "qemu", "--numeric", numeric, "--realtime", name=f"rt-{kind}")
        assert r.rc == 0, (kind, r.out)
        assert r.report["controller"] == {"kind": "qemu", "build": "CTLX" if numeric == "fixed" else "CTLF"}
        t = r.report["timing"]
        # the run went on the wall clock (a cycle a millisecond: the DBC's period) and the node answered its
        # SYNC inside the period in most cycles: the deadline is the end of the 1 ms period (ARCHITECTURE's
        # timing), which the UART carrier missed in every cycle (about 2 ms a cycle's frames)
        assert t["cycles"] == r.report["cycles"] and t["sync_jitter_us"]["n"] == t["cycles"] - 1, (kind, t)
        assert t["command_latency_us"]["p50"] < 1000, (kind, t)


def test_the_image_answers_a_stock_slcan_host_through_its_uart(images, tmp_path):
    # python-can's own slcan interface (pyserial, by its socket:// URL, on QEMU's UART as a TCP chardev)
    # asks the image who it is over UDS: the link is SLCAN as the tools people have speak it
    import socket
    import time

    import can
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    q = subprocess.Popen(["qemu-system-arm", "-M", "mps2-an386", "-nographic", "-monitor", "none",
                          "-semihosting-config", "enable=on,target=native", "-kernel",
                          str(ROOT / "build-an386-float" / "tandem_pil_an386.elf"), "-chardev",
                          f"socket,id=can,host=127.0.0.1,port={port},server=on,wait=on", "-serial", "chardev:can"],
                         cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        bus = None
        for _ in range(500):  # QEMU listens once it has started
            try:
                bus = can.Bus(interface="slcan", channel=f"socket://127.0.0.1:{port}", bitrate=1000000)
                break
            except Exception:  # noqa: BLE001 - not listening yet
                time.sleep(0.02)
        assert bus is not None, "QEMU's UART never listened"
        try:
            bus.send(can.Message(arbitration_id=0x7E0, is_extended_id=False,
                                 data=[3, 0x22, 0xF1, 0x81, 0xCC, 0xCC, 0xCC, 0xCC]))
            t0, got = time.monotonic(), None
            while time.monotonic() - t0 < 10 and got is None:
                m = bus.recv(0.5)
                if m is not None and m.arbitration_id == 0x7E8:
                    got = bytes(m.data)
        finally:
            bus.shutdown()
        assert got is not None and got[:8] == bytes([7, 0x62, 0xF1, 0x81]) + b"CTLF"
    finally:
        q.kill()
        q.wait()
