"""Benchmarks: print the figures, or put them into BENCHMARKS.md.

Benchmarks: prints the figures (and, with --write, puts them into
BENCHMARKS.md).

Each comparison is measured side by side in one run, interleaved, median of
several repeats; instruction counts come from callgrind and QEMU's -icount and
do not depend on the machine's load. Takes tens of minutes.
"""
import os
import platform
import statistics
import time

from tandem_tools import cli, paths

RESULTS, END = "<!-- results -->", "<!-- end of results -->"


def run(a):
    if a.repeats < 1:
        raise SystemExit(f"bench: --repeats takes 1 or more, not {a.repeats}")
    from tandem_tools.bench import calibration as bench_calibration
    from tandem_tools.bench import laws as bench_laws
    from tandem_tools.bench import log as bench_log
    from tandem_tools.bench import target as bench_target
    from tandem_tools.bench import hil as bench_hil
    from tandem_tools.bench.core import callgrind_instr, step_ns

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

    hl = bench_hil.figures(a.repeats, 24)

    print(f"calibration, Ceres vs scipy least_squares on a 60 s identify log ({a.repeats} interleaved repeats)...",
          flush=True)
    cal = bench_calibration.figures(paths.BUILD, a.repeats)
    print("calibration, output error beside equation error on 60 s and 10 min identify logs ...", flush=True)
    oe = bench_calibration.methods(paths.BUILD)

    print(f"log info on a 1 GiB log vs a plain lcm.EventLog loop ({a.repeats} interleaved repeats)...", flush=True)
    lg = bench_log.figures(a.repeats)

    print("target images and the core on the emulated Cortex-M4 (QEMU -icount)...", flush=True)
    tgt = bench_target.figures()

    print("the cost of each cooperative law on the emulated Cortex-M4 ...", flush=True)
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
        *bench_hil.table(hl),
        "",
        *bench_calibration.table(cal),
        "",
        *bench_calibration.methods_table(oe),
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
        path = paths.ROOT / "BENCHMARKS.md"
        old = path.read_text() if path.exists() else ""
        head = old.split(RESULTS)[0]
        # what follows the results (sections measured by hand or by other scripts) stays
        tail = old.split(END, 1)[1] if END in old else ""
        path.write_text(head + RESULTS + "\n" + text + "\n" + END + tail)
        print(f"\nwritten to {path}")



def add_parser(sub):
    p = cli.add_parser(sub, "bench", __doc__)
    p.add_argument("--repeats", type=int, default=5, help="interleaved repeats of each comparison (5)")
    p.add_argument("--write", action="store_true", help="write the results into BENCHMARKS.md")
    p.set_defaults(func=run)
