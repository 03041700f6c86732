#!/usr/bin/env python3
"""Tandem benchmarks: prints the figures (and, with --write, puts them into
BENCHMARKS.md). Each comparison is measured side by side in one run,
interleaved, median of several repeats; instruction counts come from callgrind
and do not depend on the machine's load.

  ./tandem bench [--repeats N] [--write]
"""
import argparse
import json
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BUILD = Path(os.environ.get("TANDEM_BUILD", ROOT / "build"))


def step_ns(numeric, n=200000):
    exe = "bench_narm" if numeric == "narm" else f"bench_step_{numeric}"
    out = subprocess.run([str(BUILD / "tests" / exe), str(n)], capture_output=True, text=True, check=True).stdout
    return float(re.search(r"([\d.]+) ns/step", out).group(1))


def callgrind_instr(numeric, n):
    exe = "bench_narm" if numeric == "narm" else f"bench_step_{numeric}"
    with tempfile.TemporaryDirectory() as d:
        outf = Path(d) / "cg.out"
        subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={outf}",
                        str(BUILD / "tests" / exe), str(n)],
                       capture_output=True, text=True, check=True)
        for line in outf.read_text().splitlines():
            if line.startswith("summary:") or line.startswith("totals:"):
                return int(line.split()[1])
    raise RuntimeError("no callgrind summary")


def hil_report(bus, scenario="transport"):
    with tempfile.TemporaryDirectory() as d:
        rep = Path(d) / "r.json"
        subprocess.run([str(BUILD / "hil" / "tandem_hil"), "run", str(ROOT / "hil" / "scenarios" / f"{scenario}.scn"),
                        "--bus", bus, "--quiet", "--report", str(rep)], capture_output=True, text=True, check=True)
        return rep.read_text()


def hil_rate(bus, scenario="transport"):
    r = json.loads(hil_report(bus, scenario))
    return r["cycles"] / r["wall_s"], r["sim_s"] / r["wall_s"]


def sweep_rate(workers, draws=8):
    """runs per wall-second of the envelope spec (every scenario on `draws`
    drawn testbeds) on a local Dask cluster of `workers` processes"""
    sys.path.insert(0, str(ROOT / "tools"))
    from tandem_tools import sweep
    spec = sweep.load_spec(ROOT / "examples" / "sweep" / "envelope.toml")
    spec["draws"] = draws
    t0 = time.monotonic()
    rows = sweep.run_spec(spec, workers=workers)
    return len(rows) / (time.monotonic() - t0), len(rows)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--write", action="store_true", help="write the results into BENCHMARKS.md")
    a = ap.parse_args()

    print(f"controller step, float vs fixed ({a.repeats} interleaved repeats of 200000 steps)...", flush=True)
    ns = {"float": [], "fixed": [], "narm": []}
    for _ in range(a.repeats):
        for k in ns:
            ns[k].append(step_ns(k))
    med = {k: statistics.median(v) for k, v in ns.items()}

    print("callgrind instructions per step (difference of 12000 and 2000 steps)...", flush=True)
    instr = {}
    for k in ("float", "fixed", "narm"):
        instr[k] = (callgrind_instr(k, 12000) - callgrind_instr(k, 2000)) / 10000

    print(f"lock-step HIL, inproc vs hub ({a.repeats} interleaved runs of 'transport')...", flush=True)
    rates = {"inproc": [], "hub": []}
    for _ in range(a.repeats):
        for b in rates:
            rates[b].append(hil_rate(b))
    cps = {b: statistics.median([x[0] for x in v]) for b, v in rates.items()}
    rt = {b: statistics.median([x[1] for x in v]) for b, v in rates.items()}

    print(f"sweep throughput, 1 vs 2 local Dask workers ({a.repeats} interleaved repeats)...", flush=True)
    sw = {1: [], 2: []}
    for _ in range(a.repeats):
        for w in sw:
            rate, n_runs = sweep_rate(w)
            sw[w].append(rate)
    swm = {w: statistics.median(v) for w, v in sw.items()}
    cycles = json.loads(hil_report("inproc"))["cycles"]

    print(f"calibration, Ceres vs scipy least_squares on a 60 s identify log ({a.repeats} interleaved repeats)...",
          flush=True)
    import bench_calibration
    cal = bench_calibration.figures(BUILD, a.repeats)

    print(f"log info on a 1 GiB log vs a plain lcm.EventLog loop ({a.repeats} interleaved repeats)...", flush=True)
    import bench_log
    lg = bench_log.figures(a.repeats)

    print("target images and the core on the emulated Cortex-M4 (QEMU -icount)...", flush=True)
    import bench_target
    tgt = bench_target.figures()

    print("the cost of each cooperative law on the emulated Cortex-M4 ...", flush=True)
    import bench_laws
    laws = bench_laws.figures()

    lines = [
        f"Measured {time.strftime('%Y-%m-%d')} on {platform.machine()}, {os.cpu_count()} cores "
        f"(`./tandem bench --repeats {a.repeats}`); medians of interleaved repeats.",
        "",
        "| what | float | fixed (Q31.32) | fixed / float |",
        "|---|---|---|---|",
        f"| controller step, wall clock | {med['float']:.0f} ns | {med['fixed']:.0f} ns | "
        f"{med['fixed'] / med['float']:.2f} |",
        f"| controller step, callgrind instructions | {instr['float']:.0f} | {instr['fixed']:.0f} | "
        f"{instr['fixed'] / instr['float']:.2f} |",
        "",
        "| n-arm library (chapter 3, double) | ns per step | callgrind instructions per step |",
        "|---|---|---|",
        f"| elastic law, 6-D task space, 2 arms (`TaskSpaceLaw<6, 2>::step`) | {med['narm']:.0f} | {instr['narm']:.0f} |",
        "",
        f"| lock-step HIL (`transport`, {cycles} cycles) | inproc | hub (separate firmware process) | inproc / hub |",
        "|---|---|---|---|",
        f"| cycles per wall-second | {cps['inproc']:.0f} | {cps['hub']:.0f} | {cps['inproc'] / cps['hub']:.2f} |",
        f"| simulated seconds per wall-second (x real time) | {rt['inproc']:.1f} | {rt['hub']:.1f} | |",
        "",
        f"| `./tandem sweep` (envelope spec, {n_runs} runs, in-process HIL runs) | 1 worker | 2 workers | 2 / 1 |",
        "|---|---|---|---|",
        f"| runs per wall-second | {swm[1]:.1f} | {swm[2]:.1f} | {swm[2] / swm[1]:.2f} |",
        "",
        *bench_calibration.table(cal),
        "",
        *bench_target.table(tgt),
        "",
        *bench_laws.table(laws),
        "",
        *bench_log.table(lg),
    ]
    text = "\n".join(lines)
    print()
    print(text)
    if a.write:
        path = ROOT / "BENCHMARKS.md"
        head = path.read_text().split("<!-- results -->")[0] if path.exists() else ""
        path.write_text(head + "<!-- results -->\n" + text + "\n")
        print(f"\nwritten to {path}")


if __name__ == "__main__":
    sys.exit(main())
