"""What a flash takes on an STM32G474 rather than on the host: the bus time of a real ./tandem flash
(its frames counted both ways at their worst-case stuffing, as target.py does) plus, one after the
other as the bootloader does them, the erases, the double words' programming and the CRC's reading
back, at the datasheet's typical and slowest times (firmware/ports/cortexm/g474_silicon.h, read here
so that the figures have one source); and each operation against the bootloader's watchdog at the
LSI's fast end. Run: .venv/bin/python -m tandem_tools.bench.silicon (prints BENCHMARKS.md's rows)."""
import math
import re
import tempfile

from tandem_tools import paths
from tandem_tools.bench.target import build, flash_over_hub, frame_bits

SECTOR, BLOCK = 2048, 4088


def figures_h():
    """g474_silicon.h's #defines of plain numbers"""
    text = (paths.ROOT / "firmware" / "ports" / "cortexm" / "g474_silicon.h").read_text()
    return {m[1]: int(m[2]) for m in re.finditer(r"#define (G474_\w+) (\d+)u\b", text)}


def board_time(size, bus_s, h, which):
    """seconds on a board for an image of size bytes whose frames take bus_s on the bus"""
    erase = (h[f"G474_ERASE_PAGE_US_{which}"] * 1e-6) * (1 + math.ceil(size / SECTOR))  # the descriptor too
    program = h[f"G474_PROGRAM_DW_NS_{which}"] * 1e-9 * (math.ceil(size / 8) + 3)  # and the descriptor's 3
    crc = 2 * size * h["G474_CRC_BYTE_NS_170MHZ"] * 1e-9  # the check, and the check after the commit
    return {"bus": bus_s, "erase": erase, "program": program, "crc": crc, "total": bus_s + erase + program + crc}


def figures():
    h = figures_h()
    out = {}
    with tempfile.TemporaryDirectory() as d:
        for numeric in ("float", "fixed"):
            fl = flash_over_hub(build("g474", numeric) / "tandem_fw_g474.bin", d)
            bits = sum(frame_bits(int(n)) * c for hist in (fl["dlc_sent"], fl["dlc_received"]) for n, c in hist.items())
            out[numeric] = {"bytes": fl["bytes"], "typ": board_time(fl["bytes"], bits / 1e6, h, "TYP"),
                            "max": board_time(fl["bytes"], bits / 1e6, h, "MAX")}
    wd_ms = h["G474_BOOT_WATCHDOG_MS"] * h["G474_LSI_HZ_NOMINAL"] / h["G474_LSI_HZ_MAX"]  # 470 ms
    ops = [("a page erase (the CPU stalls through it)", h["G474_ERASE_PAGE_US_MAX"] / 1e3),
           (f"the programming of a whole block ({BLOCK} bytes, {BLOCK // 8} double words)",
            BLOCK / 8 * h["G474_PROGRAM_DW_NS_MAX"] / 1e6),
           ("a 256-byte chunk of the CRC at 16 MHz (the boot decision, before the PLL)",
            256 * h["G474_CRC_BYTE_NS_16MHZ"] / 1e6)]
    return {"images": out, "watchdog_ms": wd_ms, "ops": ops}


def table(f):
    rows = ["| `./tandem flash` onto a G474 (bus, then the flash's work, one after the other) | float image | "
            "fixed image |", "|---|---|---|"]
    a, b = f["images"]["float"], f["images"]["fixed"]
    rows.append(f"| image | {a['bytes']} B | {b['bytes']} B |")
    for key, what in (("bus", "bus time at 1 Mbit/s (worst-case stuffing; the host's figure)"),
                      ("erase", "erase: the descriptor's page and the image's, typ / max"),
                      ("program", "programming, a double word at a time, typ / max"),
                      ("crc", "CRC read back twice (the check, the commit's re-check) at 170 MHz")):
        if key in ("bus", "crc"):
            rows.append(f"| {what} | {a['typ'][key] * 1e3:.0f} ms | {b['typ'][key] * 1e3:.0f} ms |")
        else:
            rows.append(f"| {what} | {a['typ'][key] * 1e3:.0f} / {a['max'][key] * 1e3:.0f} ms | "
                        f"{b['typ'][key] * 1e3:.0f} / {b['max'][key] * 1e3:.0f} ms |")
    rows.append(f"| on a board, in all, typ / max | {a['typ']['total']:.2f} / {a['max']['total']:.2f} s | "
                f"{b['typ']['total']:.2f} / {b['max']['total']:.2f} s |")
    rows.append(f"| image bytes per second: bus only, board typ / max | {a['bytes'] / a['typ']['bus'] / 1024:.1f}; "
                f"{a['bytes'] / a['typ']['total'] / 1024:.1f} / {a['bytes'] / a['max']['total'] / 1024:.1f} KiB/s | "
                f"{b['bytes'] / b['typ']['bus'] / 1024:.1f}; {b['bytes'] / b['typ']['total'] / 1024:.1f} / "
                f"{b['bytes'] / b['max']['total'] / 1024:.1f} KiB/s |")
    rows += ["", f"| the bootloader's watchdog: {f['watchdog_ms']:.0f} ms at the LSI's 34 kHz; the longest stretch "
             "between two kicks | at the slowest | of the watchdog |", "|---|---|---|"]
    for what, ms in f["ops"]:
        rows.append(f"| {what} | {ms:.2f} ms | {100 * ms / f['watchdog_ms']:.1f} % |")
    return rows


if __name__ == "__main__":
    print("\n".join(table(figures())))
