"""./tandem flash over the hub, against the host bootloader (tandem_boot) on a
model of the G474's flash (firmware/ports/sim), with the controller's Linux build standing for the
image it boots: a good image flashes, verifies, boots and gets its
parameters back; a bit flip, a cut-off transfer and a power cut between any
two frames never leave the target without a way to be flashed again; a
controller holding a payload is not flashed, and nothing is sent.

What is checked on the flash file is read independently of the bootloader
(flashcheck.py)."""
import json
import struct
import subprocess
import sys
import time

import pytest

from conftest import BUILD, ROOT, SCENARIOS, build_target
from flashcheck import APP, BASE, SIZE, committed, payload_share

TOOL = [sys.executable, "-m", "tandem_tools", "flash"]


@pytest.fixture(scope="module")
def image():
    build_target("g474")
    return (ROOT / "build-g474-float" / "tandem_fw_g474.bin").read_bytes()


class Target:
    """the board: the bootloader process on its flash file (execs the controller when the image checks)"""

    def __init__(self, tmp_path, port):
        self.flash, self.bus, self.tmp, self.proc, self.n = tmp_path / "flash.bin", f"hub:127.0.0.1:{port}", tmp_path, None, 0

    def power_on(self, *extra):
        self.off()
        self.n += 1
        self.log = self.tmp / f"boot{self.n}.log"
        self.proc = subprocess.Popen([str(BUILD / "firmware" / "tandem_boot"), "--flash", str(self.flash), "--bus",
                                      self.bus, *extra, "--app", str(BUILD / "firmware" / "tandem_fw_fixed"), "--bus",
                                      self.bus], stdout=subprocess.DEVNULL, stderr=open(self.log, "w"))
        time.sleep(0.3)

    def off(self):
        if self.proc and self.proc.poll() is None:
            self.proc.kill()
        if self.proc:
            self.proc.wait(timeout=10)

    def said(self):
        return self.log.read_text()

    def contents(self):
        return self.flash.read_bytes()


@pytest.fixture
def target(tmp_path, hub):
    t = Target(tmp_path, hub)
    yield t
    t.off()


def flash(t, img_path, *args, timeout=120):
    out = t.tmp / f"flash{time.monotonic_ns()}.json"
    p = subprocess.run([*TOOL, str(img_path), "--bus", t.bus, "--json", str(out), "--backup", str(t.tmp / "backup.csv"),
                        *args], capture_output=True, text=True, timeout=timeout)
    return p, (json.loads(out.read_text()) if out.exists() else None)


def image_file(t, data, name="app.bin"):
    f = t.tmp / name
    f.write_bytes(data)
    return f


def answers(t):
    """who answers on UDS now: 'application ...' or 'bootloader'"""
    from tandem_tools.bus import open_bus
    from tandem_tools.uds_flash import Session
    bus = open_bus(t.bus)
    s = Session(bus, 0x7E0, 0x7E8, 1.0)
    try:
        return s.who()
    finally:
        s.close()
        bus.shutdown()


def test_a_good_image_flashes_verifies_boots_and_gets_the_controllers_parameters_back(target, image):
    target.power_on()
    assert "no application" in target.said()
    img = image_file(target, image)
    p, r = flash(target, img)
    assert p.returncode == 0, p.stderr
    assert committed(target.contents(), image)
    assert target.contents()[:APP - BASE] == b"\xff" * (APP - BASE)  # the bootloader's region untouched
    assert r["after_reset"] == "application CTLX" and "booting" in target.said()
    assert r["bytes"] == len(image) and r["retries"] == 0
    # the bus cost, from the frames both ways at their worst-case stuffing: at least 70 % of classic CAN's
    # payload limit (8 bytes per 135-bit frame) goes into the image (the goal set for flashing; figures in BENCHMARKS.md)
    dlcs = [int(n) for h in (r["dlc_sent"], r["dlc_received"]) for n, c in h.items() for _ in range(c)]
    assert payload_share(len(image), dlcs) >= 0.70
    # a parameter changed on the running controller survives the next flash (backed up, restored, read back);
    # written with a bare HOST_CMD: the host controller has no cycles (no HIL drives it), so no heartbeat for
    # ./tandem params write to see
    from tandem_tools import controller as params_tool
    ctl = params_tool.Controller(target.bus)
    try:
        r_k1 = ctl.request(params_tool.opcode("PARAM_WRITE"), params_tool.schema()["model.k1"][0], 9125, -1)
    finally:
        ctl.close()
    assert r_k1 is not None and params_tool.status_name(r_k1["status"]) == "OK"
    p, r = flash(target, img)
    assert p.returncode == 0, p.stderr
    assert "model.k1,N/m,912.5," in (target.tmp / "backup.csv").read_text()
    assert r["restored"] == 1
    rd = subprocess.run([sys.executable, "-m", "tandem_tools", "params", "read", "--bus", target.bus],
                        capture_output=True, text=True, timeout=60)
    assert "model.k1,N/m,912.5," in rd.stdout
    # power off and on: the checked image boots by itself
    target.power_on()
    assert "a checked application" in target.said() and answers(target) == "application CTLX"


def test_a_bit_flipped_on_the_way_fails_the_crc_check_and_the_target_stays_flashable(target, image):
    target.power_on()
    img = image_file(target, image)
    assert flash(target, img)[0].returncode == 0
    p, r = flash(target, img, "--inject", "flip-bit:12345")
    assert p.returncode == 1 and "does not match its CRC" in p.stderr, p.stderr
    assert not committed(target.contents(), image)
    target.power_on()
    assert "no application" in target.said() and answers(target) == "bootloader"
    assert flash(target, img)[0].returncode == 0 and committed(target.contents(), image)


def test_a_transfer_cut_off_halfway_leaves_the_bootloader_in_charge(target, image):
    target.power_on()
    img = image_file(target, image)
    p, _ = flash(target, img, "--inject", "stop-after-blocks:2")
    assert p.returncode == 1, p.stderr
    target.power_on()
    assert "no application" in target.said() and answers(target) == "bootloader"
    assert flash(target, img)[0].returncode == 0 and committed(target.contents(), image)


def test_a_frame_lost_on_the_way_is_sent_again_and_the_flash_completes(target, image):
    # the 700th request frame (a consecutive frame of the second block) never reaches the bootloader: it
    # drops the half-received block unanswered, the tester times out and sends that block again
    target.power_on("--lose-frame", "700")
    img = image_file(target, image)
    p, r = flash(target, img, "--timeout", "0.5")
    assert p.returncode == 0, p.stderr
    assert r["retries"] == 1 and committed(target.contents(), image)


def test_a_power_cut_between_any_two_frames_never_leaves_the_target_without_a_bootable_path(target, image):
    img = image_file(target, image)
    target.power_on()
    p, r = flash(target, img)
    assert p.returncode == 0, p.stderr
    # every request frame of one flash reaches the bootloader (it was running): cut after the k-th, the
    # first few (who, session, erase), inside the download, around the end (exit, the CRC check's two
    # frames, reset); frames_sent counts up to the CRC check
    total = r["frames_sent"]
    cuts = sorted({1, 2, 3, 5, total // 3, total // 2, total - 3, total - 2, total - 1, total, total + 1})
    outcomes = []
    for k in cuts:
        target.flash.unlink()  # each cut from an erased part: the bootloader runs, flashing starts at once
        target.power_on("--die-after-frames", str(k))
        p, _ = flash(target, img, "--timeout", "0.5", "--retries", "0")
        assert p.returncode == 1, (k, p.stderr)
        target.power_on()  # the power comes back, the same flash
        if "a checked application" in target.said():
            assert committed(target.contents(), image), k  # only ever the complete, checked image
            outcomes.append("booted")
        else:
            outcomes.append("stayed")
            assert "staying in the bootloader" in target.said(), (k, target.said())
            assert answers(target) == "bootloader", k
        assert target.contents()[:APP - BASE] == b"\xff" * (APP - BASE), k
        p, _ = flash(target, img)
        assert p.returncode == 0 and committed(target.contents(), image), (k, p.stderr)
    # a cut after the CRC check's last frame comes after the commit (that image boots), one before it does not
    assert outcomes[-2:] == ["booted", "booted"] and set(outcomes[:-2]) == {"stayed"}, outcomes


def test_a_controller_holding_the_payload_is_not_flashed_and_nothing_is_sent(tmp_path, hub, image):
    bus = f"hub:127.0.0.1:{hub}"
    from tandem_tools.bus import open_bus
    run = subprocess.Popen([str(BUILD / "hil" / "tandem_hil"), "run", str(SCENARIOS / "step-force.scn"), "--bus", bus,
                            "--realtime", "--set", "scenario.hold=6", "--report", str(tmp_path / "r.json")],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    watch = open_bus(bus)
    try:
        time.sleep(2.5)  # past the grasp: holding
        img = tmp_path / "app.bin"
        img.write_bytes(image)
        p = subprocess.run([*TOOL, str(img), "--bus", bus], capture_output=True, text=True, timeout=60)
        assert p.returncode == 4, p.stderr
        assert "HOLD" in p.stderr and "Nothing was sent" in p.stderr
        # the node itself refuses the programming session while it holds (a tester that does not look first)
        import can
        watch.send(can.Message(arbitration_id=0x7E0, data=bytes([2, 0x10, 0x02]), is_extended_id=False))
        seen, t0 = [], time.monotonic()
        while time.monotonic() - t0 < 1.0:
            m = watch.recv(0.1)
            if m is not None and m.arbitration_id in (0x7E0, 0x7E8):
                seen.append((m.arbitration_id, bytes(m.data)))
        assert (0x7E8, bytes([3, 0x7F, 0x10, 0x22])) in seen, seen
        # and the tool before it sent no UDS request at all (the watch heard the whole bus since before it ran)
        assert [d for i, d in seen if i == 0x7E0] in ([], [bytes([2, 0x10, 0x02])]), seen
        out, _ = run.communicate(timeout=60)
    finally:
        watch.shutdown()
        if run.poll() is None:
            run.kill()
    rep = json.loads((tmp_path / "r.json").read_text())
    assert run.returncode == 0 and rep["passed"] and not rep["payload_dropped"], out


def test_images_not_for_the_application_region_are_refused_before_the_bus(tmp_path, image):
    linked_at_0 = b"\x00\x00\x02\x20" + struct.pack("<I", 0x08000101) + image[8:]  # an image without a bootloader
    cases = {"missing": (None, "no image at"), "empty": (b"", "the application region holds 64 to 489472"),
             "linked_for_0x08000000": (linked_at_0, "does not start with a vector table for the application region"),
             "too_big": (image[:8] + b"\0" * SIZE, "the application region holds 64 to 489472")}
    # the header the build writes (firmware/boot/image_header.h), found through vector 7: another board's, one
    # linked elsewhere, none
    at = struct.unpack_from("<I", image, 28)[0] - APP
    assert image[at:at + 4] == b"TNDM" and image[at + 4:at + 8] == b"G474"
    cases.update({"board_a386": (image[:at + 4] + b"A386" + image[at + 8:], "built for the board 'A386', not the G474"),
                  "header_linked_at_0": (image[:at + 8] + struct.pack("<I", BASE) + image[at + 12:],
                                         "says it is linked for 0x08000000"),
                  "no_header": (image[:28] + b"\0" * 4 + image[32:], "has no Tandem image header")})
    for name, (data, why) in cases.items():
        f = tmp_path / f"{name}.bin"
        if data is not None:
            f.write_bytes(data)
        p = subprocess.run([*TOOL, str(f), "--bus", "hub:127.0.0.1:9"], capture_output=True, text=True, timeout=30)
        assert p.returncode == 2 and why in p.stderr and "Traceback" not in p.stderr, (name, p.stderr)
    # the Cortex-M0+ image (no bootloader: linked at 0x08000000) passes a vector-table check by chance (its
    # handlers lie beyond 32 KiB); its ELF says where it is linked, beside its .bin or given itself
    build_target("m0plus")
    for img in ("tandem_fw_m0plus.bin", "tandem_fw_m0plus.elf"):
        p = subprocess.run([*TOOL, str(ROOT / "build-m0plus-fixed" / img), "--bus", "hub:127.0.0.1:9"],
                           capture_output=True, text=True, timeout=30)
        assert p.returncode == 2 and "is linked for 0x08000000, not for the application region" in p.stderr, p.stderr


def test_a_bus_that_cannot_be_opened_is_said_in_one_line_and_nothing_is_sent(tmp_path, image):
    img = tmp_path / "app.bin"
    img.write_bytes(image)
    for bus in ("socketcan:nope", "hub:127.0.0.1:9"):
        out = tmp_path / "r.json"
        p = subprocess.run([*TOOL, str(img), "--bus", bus, "--json", str(out)], capture_output=True, text=True,
                           timeout=60)
        assert p.returncode == 3 and "Traceback" not in p.stderr, p.stderr
        assert json.loads(out.read_text())["message"], p.stderr  # the JSON says why too


def test_the_bootloader_itself_refuses_an_image_with_no_vector_table_for_the_board(target):
    # a tester other than ./tandem flash (which checks the vector table first) sends 4 KiB of a counting
    # pattern, whole and with its right CRC: the bootloader refuses to commit it (NRC 0x31), stays in its
    # UDS server, and boots nothing
    import zlib
    from tandem_tools.bus import open_bus
    from tandem_tools.uds_flash import Refused, Session
    target.power_on()
    img = bytes(range(256)) * 16  # no stack in RAM (SP 0x03020100), no reset vector
    bus = open_bus(target.bus)
    s = Session(bus, 0x7E0, 0x7E8, 2.0)
    try:
        s.programming_session()
        s.erase(APP, len(img))
        block = s.download(APP, len(img)) - 2
        for k, at in enumerate(range(0, len(img), block), 1):
            s.transfer(k, img[at:at + block])
        s.exit_transfer()
        with pytest.raises(Refused, match="0x31|out of range|OutOfRange"):
            s.check_crc(zlib.crc32(img))
    finally:
        s.close()
        bus.shutdown()
    assert answers(target).startswith("bootloader")
    assert "booting" not in target.said()
