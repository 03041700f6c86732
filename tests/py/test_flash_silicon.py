"""The host bootloader (tandem_boot) on its flash model of the STM32G474 (firmware/ports/sim): a
third-party UDS tester, udsoncan's own client at its default P2/P2* handling rather than Tandem's
Session, flashes the image through an erase of the whole application region in real time (5.3 s, longer
than P2* = 5 s: the bootloader says "pending" again every 64 pages); and a power cut inside the
descriptor's erase, an image page's erase, a double word's programming and the commit leaves files a
restarted bootloader reads as "no image" and flashes again.

The figures are the datasheet's (firmware/ports/cortexm/g474_silicon.h) and ISO 14229's."""
import re
import subprocess
import sys
import threading
import time
import zlib

import pytest

from conftest import BUILD, ROOT, build_target
from flashcheck import APP, BASE, SIZE, committed

SECTOR = 2048
SILICON = (ROOT / "firmware" / "ports" / "cortexm" / "g474_silicon.h").read_text()
ERASE_TYP_S = int(re.search(r"G474_ERASE_PAGE_US_TYP (\d+)u", SILICON)[1]) / 1e6


@pytest.fixture(scope="module")
def image():
    build_target("g474")
    return (ROOT / "build-g474-float" / "tandem_fw_g474.bin").read_bytes()


def boot(tmp_path, port, *extra, log="boot.log"):
    """the board: the host bootloader on its flash files, the controller's Linux build as what it boots"""
    bus = f"hub:127.0.0.1:{port}"
    return subprocess.Popen([str(BUILD / "firmware" / "tandem_boot"), "--flash", str(tmp_path / "flash.bin"), "--bus",
                             bus, *extra, "--app", str(BUILD / "firmware" / "tandem_fw_float"), "--bus", bus],
                            stdout=subprocess.DEVNULL, stderr=open(tmp_path / log, "w"))


class Pendings:
    """counts the bootloader's "response pending" (03 7F 31 78) frames on the bus, and when they came"""

    def __init__(self, port):
        from tandem_tools.bus import open_bus
        self.bus, self.at, self.stop = open_bus(f"hub:127.0.0.1:{port}"), [], False
        self.t = threading.Thread(target=self.run, daemon=True)
        self.t.start()

    def run(self):
        while not self.stop:
            m = self.bus.recv(0.1)
            if m is not None and m.arbitration_id == 0x7E8 and bytes(m.data[:4]) == b"\x03\x7f\x31\x78":
                self.at.append(time.monotonic())

    def close(self):
        self.stop = True
        self.t.join(5)
        self.bus.shutdown()


def test_udsoncans_own_client_at_its_default_p2_handling_flashes_through_a_long_erase_with_repeated_pendings(
        tmp_path, hub, image):
    import isotp
    import udsoncan
    from udsoncan.client import Client
    from udsoncan.connections import PythonIsoTpConnection
    from tandem_tools.bus import open_bus

    proc = boot(tmp_path, hub, "--wall-clock")
    time.sleep(0.3)
    seen = Pendings(hub)
    bus = open_bus(f"hub:127.0.0.1:{hub}")
    # the transport sends a request whole before udsoncan's timer starts (can-isotp's blocking send, as a
    # tester's hardware would); the timing is udsoncan's default: P2 and P2* as the server advertises them
    # (use_server_timing). Its overall cap per request (request_timeout, 5 s by default, which no pending
    # extends and ISO 14229 does not have) is raised past the erase
    stack = isotp.CanStack(bus, address=isotp.Address(isotp.AddressingMode.Normal_11bits, txid=0x7E0, rxid=0x7E8),
                           params={"blocking_send": True, "max_frame_size": 4095})
    cfg = dict(udsoncan.configs.default_client_config)
    assert cfg["use_server_timing"] is True
    cfg["request_timeout"] = 30
    region = SIZE - (APP - BASE) - SECTOR
    try:
        with Client(PythonIsoTpConnection(stack), config=cfg) as c:
            r = c.change_session(2)
            assert (r.service_data.p2_server_max, r.service_data.p2_star_server_max) == (0.05, 5.0)
            t0 = time.monotonic()
            c.start_routine(0xFF00, bytes([0x44]) + APP.to_bytes(4, "big") + region.to_bytes(4, "big"))
            took = time.monotonic() - t0
            loc = udsoncan.MemoryLocation(APP, len(image), address_format=32, memorysize_format=32)
            block = c.request_download(loc).service_data.max_length - 2
            for k, at in enumerate(range(0, len(image), block)):
                c.transfer_data((k + 1) & 0xFF, image[at:at + block])
            c.request_transfer_exit()
            r = c.start_routine(0x0202, zlib.crc32(image).to_bytes(4, "big"))
            assert r.service_data.routine_status_record == b"\x00"
            c.ecu_reset(1)
    finally:
        seen.close()
        bus.shutdown()
    time.sleep(0.5)
    proc.kill()
    proc.wait(10)
    said = (tmp_path / "boot.log").read_text()
    # 239 pages and the descriptor's at 22.02 ms each, in real time; a pending before each 64 (and one
    # before the CRC check), each inside P2* of the one before
    pages = region // SECTOR + 1
    assert took >= pages * ERASE_TYP_S > 5.0, said
    erase_pendings = [t for t in seen.at if t - t0 < took]
    assert len(erase_pendings) == -(-pages // 64), said
    assert max(b - a for a, b in zip(erase_pendings, erase_pendings[1:])) < 5.0
    assert committed((tmp_path / "flash.bin").read_bytes(), image)
    assert "booting" in said, said


def ops_of_a_flash(n):
    """the flash's operations in a flash of n bytes, in order: the descriptor's page, the image's pages,
    its double words, the descriptor's three (boot.h's commit)"""
    pages = -(-n // SECTOR)
    return {"descriptor erase": 1, "image page erase": 2, "programming": 1 + pages + 100,
            "commit": 1 + pages + -(-n // 8) + 2}


@pytest.mark.parametrize("where", ["descriptor erase", "image page erase", "programming", "commit"])
def test_a_power_cut_inside_an_operation_leaves_a_board_that_comes_up_in_its_bootloader_and_flashes(
        tmp_path, hub, image, where):
    op = ops_of_a_flash(len(image))[where]
    # an image on the board first, so that the cut has an old descriptor to tear
    proc = boot(tmp_path, hub, log="first.log")
    time.sleep(0.3)
    tool = [sys.executable, "-m", "tandem_tools", "flash", "--bus", f"hub:127.0.0.1:{hub}"]
    img = tmp_path / "app.bin"
    img.write_bytes(image)
    p = subprocess.run([*tool, str(img)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    proc.kill()
    proc.wait(10)
    proc = boot(tmp_path, hub, "--stay", "--cut-in-op", str(op), log="cut.log")
    time.sleep(0.3)
    p = subprocess.run([*tool, str(img), "--deadline", "60"], capture_output=True, text=True, timeout=300)
    assert proc.wait(30) == 9
    assert p.returncode != 0 and "Traceback" not in p.stderr, p.stderr
    said = (tmp_path / "cut.log").read_text()
    assert f"power cut in operation {op}," in said, said
    torn = (tmp_path / "flash.bin.ecc").read_bytes().count(2)
    assert torn == 1, said  # one double word left between states
    # power back: the bootloader reads what the cut left and stays; a full flash goes through
    proc = boot(tmp_path, hub, log="after.log")
    time.sleep(0.3)
    try:
        p = subprocess.run([*tool, str(img)], capture_output=True, text=True, timeout=300)
        assert p.returncode == 0, p.stderr
    finally:
        proc.kill()
        proc.wait(10)
    after = (tmp_path / "after.log").read_text()
    assert "staying in the bootloader" in after.splitlines()[0], after
    if where == "commit":
        assert "a damaged application descriptor" in after or "no application" in after, after
    assert committed((tmp_path / "flash.bin").read_bytes(), image)
    assert (tmp_path / "flash.bin.ecc").read_bytes().count(2) == 0  # the erase wiped the torn cell


def test_an_image_that_checks_but_never_comes_up_falls_back_to_the_bootloader_and_is_replaced_over_can(
        tmp_path, hub, image):
    # the host cannot run the Cortex-M image, so what the board "runs" is chosen here by what its flash
    # holds (a test double for the image's behaviour): the hanging image (the good one with a byte of its
    # body changed: its vector table and header still fit, its CRC is its own) never says it is up; any
    # other is the controller's Linux build
    hang = bytearray(image)
    hang[-1] ^= 0xFF
    (tmp_path / "hang.bin").write_bytes(hang)
    bus = f"hub:127.0.0.1:{hub}"
    runs = ("if cmp -s -i {skip}:0 -n {n} \"$1\" \"$2\"; then exec sleep 600; fi; shift 2; exec \"$@\""
            .format(skip=APP - BASE, n=len(hang)))
    log = open(tmp_path / "boot.log", "w")
    proc = subprocess.Popen([str(BUILD / "firmware" / "tandem_boot"), "--flash", str(tmp_path / "flash.bin"),
                             "--bus", bus, "--up-within", "3", "--app", "sh", "-c", runs, "sh",
                             str(tmp_path / "flash.bin"), str(tmp_path / "hang.bin"),
                             str(BUILD / "firmware" / "tandem_fw_float"), "--bus", bus],
                            stdout=subprocess.DEVNULL, stderr=log)
    tool = [sys.executable, "-m", "tandem_tools", "flash", "--bus", bus]
    try:
        time.sleep(0.3)
        p = subprocess.run([*tool, str(tmp_path / "hang.bin")], capture_output=True, text=True, timeout=300)
        assert p.returncode != 0, p.stdout  # committed, and then nothing answers as an application
        # three starts of 3 s each, then the bootloader stays and answers
        deadline = time.monotonic() + 60
        while "staying in the bootloader" not in (tmp_path / "boot.log").read_text().split("booting")[-1]:
            assert time.monotonic() < deadline, (tmp_path / "boot.log").read_text()
            time.sleep(0.5)
        said = (tmp_path / "boot.log").read_text()
        assert said.count("did not come up within 3 s") == 3, said
        assert "(start 3 of 3)" in said and "did not come up in 3 starts" in said, said
        p = subprocess.run([*tool, str(image_path(tmp_path, image)), "--json", str(tmp_path / "r.json")],
                           capture_output=True, text=True, timeout=300)
        assert p.returncode == 0, p.stderr
        assert committed((tmp_path / "flash.bin").read_bytes(), image)
        import json
        assert json.loads((tmp_path / "r.json").read_text())["after_reset"] == "application CTLF"
    finally:
        proc.kill()
        proc.wait(10)


def image_path(tmp_path, image):
    p = tmp_path / "app.bin"
    p.write_bytes(image)
    return p
