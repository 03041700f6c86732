"""The controller as a Cortex-M image (./tandem build --target): it links for
an STM32G474-class Cortex-M4F and, in the fixed-point build, for a Cortex-M0+
without an FPU, with no floating-point helper in the image."""
import re
import subprocess

import pytest

from conftest import ROOT

TANDEM = str(ROOT / "tandem")


def build(board, *args):
    p = subprocess.run([TANDEM, "build", "--target", board, *args], capture_output=True, text=True, timeout=900)
    return p


def calls(elf):
    """{function: set of __aeabi_* helpers it calls}, from the disassembly"""
    out = subprocess.run(["arm-none-eabi-objdump", "-d", str(elf)], capture_output=True, text=True, check=True).stdout
    fn, found = None, {}
    for line in out.splitlines():
        m = re.match(r"^[0-9a-f]+ <([^>]+)>:$", line)
        if m:
            fn = m.group(1)
        m = re.search(r"\bbl\w*\s+[0-9a-f]+ <(__aeabi_\w+)>", line)
        if m and fn:
            found.setdefault(fn, set()).add(m.group(1))
    return found


def symbols(elf):
    out = subprocess.run(["arm-none-eabi-nm", str(elf)], capture_output=True, text=True, check=True).stdout
    return {line.split()[-1] for line in out.splitlines() if line.strip()}


@pytest.fixture(scope="module")
def m0plus():
    p = build("m0plus")
    assert p.returncode == 0, p.stdout + p.stderr
    return ROOT / "build-m0plus-fixed" / "tandem_fw_m0plus.elf", p.stdout


@pytest.fixture(scope="module")
def g474():
    p = build("g474")
    assert p.returncode == 0, p.stdout + p.stderr
    return ROOT / "build-g474-float" / "tandem_fw_g474.elf", p.stdout


def test_the_fixed_point_node_links_for_a_cortex_m0plus_without_any_floating_point_helper(m0plus):
    elf, _ = m0plus
    syms = symbols(elf)
    soft_float = sorted(s for s in syms if re.match(r"__aeabi_[fd]|__aeabi_[ilu]?[fd]2|__aeabi_.*[fd]$", s)
                        and not re.match(r"__aeabi_(l|ul|i|ui)div", s))
    assert not soft_float, soft_float
    # and the whole node is in it: the step, the host requests, the frame decoding
    for s in ("ctl_ctrl_step", "ctl_ctrl_request_move", "fw_app_on_frame", "fw_app_tick", "Reset_Handler"):
        assert s in syms, s


def test_the_float_node_on_the_m4f_does_its_arithmetic_on_the_fpu(g474):
    elf, out = g474
    assert (elf.with_suffix(".bin")).stat().st_size > 4096 and (elf.with_suffix(".hex")).exists()
    # our code calls no soft-float arithmetic; conversions between float and 64-bit integers
    # (no M4 instruction for them) are the only helpers it reaches
    ours = {fn: h for fn, h in calls(elf).items() if not fn.startswith("__aeabi")}
    used = set().union(*ours.values()) if ours else set()
    assert used <= {"__aeabi_f2lz", "__aeabi_f2ulz", "__aeabi_l2f", "__aeabi_ul2f", "__aeabi_ldivmod", "__aeabi_uldivmod",
                    "__aeabi_lmul"}, used
    dis = subprocess.run(["arm-none-eabi-objdump", "-d", str(elf)], capture_output=True, text=True).stdout
    assert re.search(r"\bvmul\.f32\b", dis) and re.search(r"\bvadd\.f32\b", dis)


def test_the_size_report_fits_the_boards(g474, m0plus):
    for (elf, out), flash, ram in ((g474, 512 * 1024, 128 * 1024), (m0plus, 128 * 1024, 36 * 1024)):
        f = int(re.search(r"flash\s+(\d+) of (\d+)", out).group(1))
        r = int(re.search(r"RAM\s+(\d+) of (\d+)", out).group(1))
        s = int(re.search(r"stack\s+(\d+) bytes at most", out).group(1))
        assert 0 < f < flash and 0 < r and r + s < ram, out


def test_the_m0plus_image_fits_a_64_kib_part_with_a_4_kib_stack(m0plus):
    """The size a Cortex-M0+ without a 32x32->64 multiplier is bought in: at most 64 KiB of flash and a
    stack bound of 4 KiB. The Q31.32 product inlined at each use had doubled it (126 KB, 7.7 KB)."""
    _, out = m0plus
    f = int(re.search(r"flash\s+(\d+) of", out).group(1))
    s = int(re.search(r"stack\s+(\d+) bytes at most", out).group(1))
    assert f <= 64 * 1024 and s <= 4 * 1024, out


def test_a_board_without_fpu_refuses_the_float_core_and_unknown_boards_are_named():
    p = build("m0plus", "--numeric", "float")
    assert p.returncode == 2 and "no FPU" in p.stderr
    p = build("esp32")
    assert p.returncode == 2 and "unknown board 'esp32'" in p.stderr


def addresses(elf):
    out = subprocess.run(["arm-none-eabi-nm", str(elf)], capture_output=True, text=True, check=True).stdout
    return {p[2]: int(p[0], 16) for p in (line.split() for line in out.splitlines()) if len(p) == 3}


def test_the_g474_build_makes_a_bootloader_and_a_node_that_find_each_other(g474):
    import struct
    app_elf, out = g474
    boot_elf = app_elf.with_name("tandem_boot_g474.elf")
    app, boot = addresses(app_elf), addresses(boot_elf)
    # the bootloader fills the first 32 KiB from the reset address; the node starts at the application region
    # (firmware/ports/cortexm/g474_layout.h: 0x08008000) with its own vector table, which its reset handler points VTOR at
    boot_bin, app_bin = boot_elf.with_suffix(".bin").read_bytes(), app_elf.with_suffix(".bin").read_bytes()
    assert len(boot_bin) <= 32 * 1024
    sp, reset = struct.unpack_from("<II", boot_bin)
    assert sp == 0x20020000 and 0x08000000 <= reset - 1 < 0x08008000 and reset - 1 == boot["Reset_Handler"]
    sp, reset = struct.unpack_from("<II", app_bin)
    assert sp == 0x20020000 and reset - 1 == app["Reset_Handler"] and 0x08008000 <= reset - 1 < 0x0807F800
    # the CAN receive interrupt (FDCAN1_IT0, IRQ 21) reaches the node's driver
    (fdcan,) = struct.unpack_from("<I", app_bin, (16 + 21) * 4)
    assert fdcan - 1 == app["FDCAN1_IT0_IRQHandler"]
    # the bootloader polls its FDCAN and has no handler for it: that vector traps (so it must never enable the
    # interrupt: board_init(..., irq = false); a review found the first version did, and would hang on a frame)
    (boot_fdcan,) = struct.unpack_from("<I", boot_bin, (16 + 21) * 4)
    assert boot_fdcan - 1 == boot["Default_Handler"]
    # the hand-over word lies at one address in both images (the first word of RAM, kept over a reset)
    assert app["boot_request"] == boot["boot_request"] == 0x20000000
    # the bootloader holds the UDS server and the flash driver, and no floating point at all
    for s in ("boot_on_frame", "boot_app_check", "g474_flash", "board_can_poll", "board_watchdog_kick"):
        assert s in boot, s
    assert not [s for s in boot if s.startswith(("__aeabi_f", "__aeabi_d"))]
    assert "tandem_boot_g474.elf" in out and "of 30720 bytes" in out
