#!/usr/bin/env python3
"""Target figures for BENCHMARKS.md: the images' sizes (./tandem build
--target) and the control core's instructions per cycle on the emulated
Cortex-M4 (tools/target_replay.py on a `transport` run of each numeric
build). Instruction counts come from QEMU's -icount and do not depend on the
machine's load; the time at 170 MHz rests on the CPI stated in the table.

  bench_target.py          print the table
"""
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BUILD = Path(os.environ.get("TANDEM_BUILD", ROOT / "build"))
sys.path.insert(0, str(ROOT / "tools"))
import target_report  # noqa: E402

IMAGES = [("g474", "float"), ("g474", "fixed"), ("m0plus", "fixed")]


def build(board, numeric):
    subprocess.run([str(ROOT / "tandem"), "build", "--target", board, "--numeric", numeric], check=True,
                   capture_output=True, text=True)
    return ROOT / f"build-{board}-{numeric}"


def figures():
    sizes = {f"{b} {n}": target_report.report(build(b, n), b) for b, n in IMAGES}
    replay = {}
    with tempfile.TemporaryDirectory() as d:
        for numeric in ("fixed", "float"):
            build("an386", numeric)
            log, out = Path(d) / f"{numeric}.lcm", Path(d) / f"{numeric}.json"
            subprocess.run([str(BUILD / "hil" / "tandem_hil"), "run", str(ROOT / "hil" / "scenarios" / "transport.scn"),
                            "--numeric", numeric, "--bus", "inproc", "--quiet", "--log", str(log)], check=True,
                           capture_output=True)
            subprocess.run([sys.executable, str(ROOT / "tools" / "target_replay.py"), str(log), "--no-build",
                            "--numeric", numeric, "--json", str(out)], check=True, capture_output=True)
            replay[numeric] = json.loads(out.read_text())
    return {"sizes": sizes, "replay": replay}


def table(f):
    rows = ["| image (`./tandem build --target BOARD --numeric N`) | flash | RAM (.data + .bss) | stack bound |",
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
    a, b = fl["host_request"]["max"], fx["host_request"]["max"]
    rows.append(f"| a MOVE request (its whole grasp check, in one frame handler) | {a:.0f} ({a * us / 1000:.2f} ms) | "
                f"{b:.0f} ({b * us / 1000:.2f} ms) | {b / a:.2f} |")
    rows.append(f"| outputs against the host build | {fl['max_current_diff_pct']:.3f} % of the current limit at most | "
                f"{fx['identical_cycles']} of {fx['cycles']} cycles identical | |")
    rows += ["", f"Times at {mhz:g} MHz with a CPI of {cpi:g} assumed (a Cortex-M4 from flash behind the STM32's "
             "accelerator; QEMU counts instructions, not cycles). The 1 ms period's 10 % is 100 us."]
    return rows


if __name__ == "__main__":
    print("\n".join(table(figures())))
