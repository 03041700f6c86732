"""What ./tandem flash checks of an image before anything goes on the bus: the
board's flash layout (from its layout header), the ELF's link address and
core, the vector table and the image header the build writes
(firmware/boot/image_header.h). The bootloader checks the same itself."""
import re
import struct
import subprocess
from pathlib import Path

from tandem_tools import paths


def layout():
    """the flash layout, from the board's layout header (the one definition the linker scripts and the
    bootloader take it from)"""
    text = (paths.ROOT / "firmware" / "ports" / "cortexm" / "g474_layout.h").read_text()
    vals = {}
    for name, expr in re.findall(r"^#define BOOT_G474_(\w+) (.+?)\s*$", text, re.M):
        expr = re.sub(r"G474_U\(([^)]*)\)", r"\1", expr)
        expr = re.sub(r"BOOT_G474_(\w+)", lambda m: str(vals[m.group(1)]), expr)
        vals[name] = eval(expr, {"__builtins__": {}})  # integer arithmetic of a header we own
    desc = vals["BASE"] + vals["SIZE"] - vals["SECTOR"]
    return {"base": vals["BASE"], "app_start": vals["APP_START"], "desc": desc, "sector": vals["SECTOR"]}


def elf_facts(path):
    """(the lowest physical address the ELF loads at, its CPU architecture) from its headers"""
    r = subprocess.run(["arm-none-eabi-readelf", "-lW", str(path)], capture_output=True, text=True)
    loads = [int(line.split()[3], 16) for line in r.stdout.splitlines()
             if line.split()[:1] == ["LOAD"] and int(line.split()[5], 16) > 0]  # PhysAddr, with bytes in the file
    a = subprocess.run(["arm-none-eabi-readelf", "-A", str(path)], capture_output=True, text=True).stdout
    arch = next((line.split(":", 1)[1].strip() for line in a.splitlines() if "Tag_CPU_arch:" in line), None)
    return (min(loads) if loads else None), arch


def to_binary(path, fmt=None):
    out = Path(subprocess.run(["mktemp"], capture_output=True, text=True, check=True).stdout.strip())
    r = subprocess.run(["arm-none-eabi-objcopy", *(["-I", fmt] if fmt else []), "-O", "binary", str(path), str(out)],
                       capture_output=True, text=True)
    data = out.read_bytes() if r.returncode == 0 else None
    out.unlink(missing_ok=True)  # objcopy removes its output when it fails
    if data is None:
        raise SystemExit(f"flash: cannot convert '{path}' to a binary: {r.stderr.strip()}")
    return data


def check_elf(elf, path, lay):
    """an ELF (the image's own, or the one a .bin was made from) linked for the region, for a Cortex-M4"""
    at, arch = elf_facts(elf)
    if at is not None and at != lay["app_start"]:
        raise SystemExit(f"flash: '{path}' is linked for 0x{at:08X}, not for the application region at "
                         f"0x{lay['app_start']:08X} (./tandem build --target g474 links it there)")
    if arch and arch != "v7E-M":
        raise SystemExit(f"flash: '{path}' is built for an Armv{arch[1:]} core, not the G474's Cortex-M4 (v7E-M)")


def load_image(path, lay):
    p = Path(path)
    if p.is_dir():
        raise SystemExit(f"flash: '{path}' is a folder, not an image")
    if not p.is_file():
        raise SystemExit(f"flash: no image at '{path}'")
    where = f"the application region at 0x{lay['app_start']:08X}"
    if p.suffix == ".elf":
        check_elf(p, path, lay)
        data = to_binary(p)
    elif p.suffix == ".hex":
        data = to_binary(p, "ihex")
    else:
        data = p.read_bytes()
        # a raw binary carries no link address: the ELF it was made from (./tandem build puts it beside) does
        elf = p.with_suffix(".elf")
        if elf.is_file() and to_binary(elf) == data:
            check_elf(elf, path, lay)
    room = lay["desc"] - lay["app_start"]
    if not 64 <= len(data) <= room:
        raise SystemExit(f"flash: '{path}' is {len(data)} bytes; the application region holds 64 to {room}")
    # the core's vector table: the stack in the G474's RAM, and every handler given a Thumb address inside the
    # image as linked for the region (an image linked elsewhere points outside it)
    vec = [int.from_bytes(data[4 * k:4 * k + 4], "little") for k in range(16)]
    inside = [v == 0 or 7 <= k <= 10 or (v & 1 and lay["app_start"] <= v - 1 < lay["app_start"] + len(data))
              for k, v in enumerate(vec[1:], start=1)]  # 7-10: the core's reserved entries
    if not (0x20000000 < vec[0] <= 0x20020000 and vec[1] and all(inside)):
        bad = next((k + 1 for k, ok in enumerate(inside) if not ok), 1)
        raise SystemExit(f"flash: '{path}' does not start with a vector table for {where} (stack 0x{vec[0]:08X}, "
                         f"vector {bad} 0x{vec[bad]:08X}): is it linked for the board (./tandem build --target g474)?")
    check_header(data, vec, path, lay)
    return data


def header_defs():
    """the image header's constants, from the one header the firmware takes them from"""
    text = (paths.ROOT / "firmware" / "boot" / "image_header.h").read_text()
    return {k: int(v, 0) for k, v in re.findall(r"^#define TANDEM_(\w+) (0x[0-9A-Fa-f]+|\d+)u?\b", text, re.M)}


def check_header(data, vec, path, lay):
    """the header the build writes after the vector table (firmware/boot/image_header.h): for the G474,
    linked for the application region. The bootloader checks the same; said here before anything is sent"""
    h = header_defs()
    at = vec[h["IMAGE_HEADER_VECTOR"]] - lay["app_start"]
    words = struct.unpack_from("<4I", data, at) if at % 4 == 0 and 0 <= at <= len(data) - 16 else None
    if not words or words[0] != h["IMAGE_MAGIC"]:
        raise SystemExit(f"flash: '{path}' has no Tandem image header (vector {h['IMAGE_HEADER_VECTOR']} "
                         f"0x{vec[h['IMAGE_HEADER_VECTOR']]:08X}): the bootloader would refuse it; an image from "
                         "./tandem build --target g474 has one")
    _, board, link, version = words
    if board != h["BOARD_G474"]:
        name = board.to_bytes(4, "little").decode("ascii", "replace")
        raise SystemExit(f"flash: '{path}' is built for the board '{name}', not the G474 ('G474')")
    if link != lay["app_start"]:
        raise SystemExit(f"flash: '{path}' says it is linked for 0x{link:08X}, not for the application region at "
                         f"0x{lay['app_start']:08X}")
    if version != h["IMAGE_VERSION"]:
        raise SystemExit(f"flash: '{path}' has an image header of version {version}; this bootloader knows "
                         f"{h['IMAGE_VERSION']}")
