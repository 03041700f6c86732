"""Target figures for BENCHMARKS.md: the images' sizes (./tandem build
--target) and the control core's instructions per cycle on the emulated
Cortex-M4 (target-replay on a `transport` run of each numeric build). Instruction counts come from QEMU's -icount and do not depend on the
machine's load; the time at 170 MHz rests on the CPI stated in the table.
"""
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from tandem_tools import image, paths

IMAGES = [("g474", "float"), ("g474", "fixed"), ("m0plus", "fixed")]


def build(board, numeric):
    subprocess.run([str(paths.TANDEM), "build", "--target", board, "--numeric", numeric], check=True,
                   capture_output=True, text=True)
    return paths.target_build(board, numeric)


def frame_bits(dlc):
    """a classic CAN data frame with an 11-bit id, worst-case stuffing (docs/protocol.md's bus budget; the
    tests compute it in tests/py/flashcheck.py on their own)"""
    return 47 + 8 * dlc + (33 + 8 * dlc) // 4


def flash_over_hub(img, d):
    """one ./tandem flash of img onto a host bootloader on a hub: the tool's JSON"""
    hub = subprocess.Popen([str(paths.HUB), "--port", "0"], stdout=subprocess.PIPE, text=True)
    port = hub.stdout.readline().strip().rsplit(":", 1)[1]
    bus = f"hub:127.0.0.1:{port}"
    boot = subprocess.Popen([str(paths.BUILD / "firmware" / "tandem_boot"), "--flash", str(Path(d) / "flash.bin"), "--bus",
                             bus, "--app", str(paths.BUILD / "firmware" / "tandem_fw_fixed"), "--bus", bus],
                            stderr=subprocess.DEVNULL)
    try:
        time.sleep(0.3)
        out = Path(d) / "flash.json"
        subprocess.run([sys.executable, "-m", "tandem_tools", "flash", str(img), "--bus", bus, "--json",
                        str(out), "--no-restore"], check=True, capture_output=True)
        return json.loads(out.read_text())
    finally:
        boot.kill()
        hub.terminate()
        boot.wait()
        hub.wait()


def figures():
    sizes = {f"{b} {n}": image.report(build(b, n), b) for b, n in IMAGES}
    g474 = paths.target_build("g474", "float")
    sizes["g474 bootloader"] = image.report(g474, "g474", g474 / "tandem_boot_g474.elf", "boot_g474")
    replay = {}
    with tempfile.TemporaryDirectory() as d:
        for numeric in ("fixed", "float"):
            build("an386", numeric)
            log, out = Path(d) / f"{numeric}.lcm", Path(d) / f"{numeric}.json"
            subprocess.run([str(paths.HIL), "run", str(paths.SCENARIOS / "transport.scn"),
                            "--numeric", numeric, "--bus", "inproc", "--quiet", "--log", str(log)], check=True,
                           capture_output=True)
            subprocess.run([sys.executable, "-m", "tandem_tools", "target-replay", str(log), "--no-build",
                            "--numeric", numeric, "--json", str(out)], check=True, capture_output=True)
            replay[numeric] = json.loads(out.read_text())
        fl = flash_over_hub(build("g474", "float") / "tandem_fw_g474.bin", d)
    bits = sum(frame_bits(int(n)) * c for h in (fl["dlc_sent"], fl["dlc_received"]) for n, c in h.items())
    fl["bus_seconds"] = bits / 1e6
    fl["bytes_per_bus_second"] = fl["bytes"] / fl["bus_seconds"]
    fl["payload_limit"] = 8 / (frame_bits(8) / 1e6)  # eight bytes in every longest frame, back to back
    return {"sizes": sizes, "replay": replay, "flash": fl}


def table(f):
    rows = ["| image (`./tandem build --target BOARD --numeric N`) | flash | RAM (.data, .bss, .noinit) | stack bound |",
            "|---|---|---|---|"]
    for name, r in f["sizes"].items():
        rows.append(f"| {name} | {r['flash_bytes']} B of {r['flash_total'] // 1024} KiB | {r['ram_bytes']} B of "
                    f"{r['ram_total'] // 1024} KiB | {r['stack_bound_bytes']} B |")
    fx, fl = f["replay"]["fixed"], f["replay"]["float"]
    cpi, mhz = fx["assumed"]["cpi"], fx["assumed"]["mhz"]
    us = cpi / mhz
    rows += ["", f"| Cortex-M4 (QEMU mps2-an386, -icount), `transport` ({fx['cycles']} cycles) | float (FPU) | "
             f"fixed (Q31.32) | fixed / float |", "|---|---|---|---|"]
    for key, what in (("mean", "mean"), ("p99", "99th percentile"), ("max", "largest")):
        a, b = fl["control"][key], fx["control"][key]
        rows.append(f"| instructions per cycle (frames in, the step among them), {what} | {a:.0f} ({a * us:.1f} us) | "
                    f"{b:.0f} ({b * us:.1f} us) | {b / a:.2f} |")
    a, b = fl["checking"]["max"], fx["checking"]["max"]
    rows.append(f"| a cycle with a slice of a move's grasp check ({fx['checking']['n']} of them), largest | "
                f"{a:.0f} ({a * us:.1f} us) | {b:.0f} ({b * us:.1f} us) | {b / a:.2f} |")
    a, b = fl["cycle_max"], fx["cycle_max"]
    rows.append(f"| the busiest cycle of the run | {a:.0f} ({100 * a * us / 1000:.1f} % of the period) | "
                f"{b:.0f} ({100 * b * us / 1000:.1f} % of the period) | {b / a:.2f} |")
    rows.append(f"| outputs against the host build | {fl['max_current_diff_pct']:.3f} % of the current limit at most | "
                f"{fx['identical_cycles']} of {fx['cycles']} cycles identical | |")
    fl = f["flash"]
    frames = fl["frames_sent"] + fl["frames_received"]
    rows += ["", f"| `./tandem flash` of the g474 image ({fl['bytes']} bytes) onto the host bootloader | figure |",
             "|---|---|",
             f"| frames both ways (tester out, bootloader in) | {fl['frames_sent']} + {fl['frames_received']} = {frames} |",
             f"| bus time at 1 Mbit/s, every frame at its worst-case stuffing | {fl['bus_seconds'] * 1000:.1f} ms |",
             f"| image bytes per bus-second | {fl['bytes_per_bus_second'] / 1024:.1f} KiB/s, "
             f"{100 * fl['bytes_per_bus_second'] / fl['payload_limit']:.1f} % of the classic-CAN payload limit "
             f"({fl['payload_limit'] / 1024:.1f} KiB/s: 8 bytes per {frame_bits(8)} bits) |",
             f"| wall clock over the hub (loopback TCP, ISO-TP in Python) | {fl['rate_bytes_per_s'] / 1024:.1f} KiB/s |"]
    vm = paths.BUILD / "vmtest" / "flash_good.json"  # the VM suite's flash on vcan0 (tests/vm/guest_suite.sh)
    if vm.exists():
        v = json.loads(vm.read_text())
        when = time.strftime("%Y-%m-%d", time.localtime(vm.stat().st_mtime))
        rows.append(f"| wall clock on vcan0 in the VM suite's guest (qemu TCG, {v['transport']}; its run of {when}) | "
                    f"{v['rate_bytes_per_s'] / 1024:.1f} KiB/s |")
    rows += ["", f"Times at {mhz:g} MHz with a CPI of {cpi:g} assumed (a Cortex-M4 from flash behind the STM32's "
             "accelerator; QEMU counts instructions, not cycles). The 1 ms period's 10 % is 100 us."]
    return rows


if __name__ == "__main__":
    print("\n".join(table(figures())))
