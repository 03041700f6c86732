"""The lock-step HIL's speed and where its cycle goes, and the sweep's
throughput: `python -m tandem_tools.bench.hil [--repeats N]` prints the
tables kept in BENCHMARKS.md (a few minutes).

- where a `transport` cycle goes: callgrind's instructions of the whole run
  loop against the plant's step (ODE and the carriages at the configured
  substeps, the bound the rest of the cycle is held to) and ODE's world step
  alone; instruction counts do not depend on the machine's load;
- wall clock: cycles per second in process and over the loopback hub,
  interleaved repeats, medians;
- the sweep: runs per second of the envelope spec on 1 and 2 local Dask
  workers, each run on the worker's kept `tandem_hil serve` process against
  a process started per run, interleaved; the cluster's own start-up is
  timed apart (a sweep pays it once).
"""
import argparse
import json
import re
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

from tandem_tools import paths


def cycle_shares(scenario="transport"):
    """instructions of the run loop, the plant's step and ODE's dWorldStep, and the cycle count"""
    from tandem_tools.bench.core import hil_report
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "cg.out"
        subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", str(paths.HIL), "run",
                        str(paths.SCENARIOS / f"{scenario}.scn"), "--bus", "inproc", "--quiet"],
                       capture_output=True, text=True, check=True)
        ann = subprocess.run(["callgrind_annotate", "--inclusive=yes", str(out)], capture_output=True, text=True,
                             check=True).stdout
    def inclusive(symbol):
        for line in ann.splitlines():
            m = re.match(r"\s*([\d,]+) \([\s\d.]+%\)\s+\S*?:" + re.escape(symbol) + r"[\s(]", line)
            if m:
                return int(m.group(1).replace(",", ""))
        raise RuntimeError(f"callgrind: no {symbol}")
    cycles = json.loads(hil_report("inproc", scenario))["cycles"]
    return {"run": inclusive("tandem::Runner::run()"), "plant": inclusive("tandem::Plant::step(double)"),
            "ode": inclusive("dWorldStep"), "cycles": cycles}


def sweep_rate(workers, served, draws):
    """runs per wall-second of the envelope spec's first `draws` testbeds, the cluster started beforehand;
    and the cluster's start-up (s)"""
    from tandem_tools import sweep
    spec = sweep.load_spec(paths.ROOT / "examples" / "sweep" / "envelope.toml")
    spec["draws"] = draws
    t0 = time.monotonic()
    client, cluster = sweep.client_for(None, workers)
    client.wait_for_workers(workers)
    t1 = time.monotonic()
    try:
        rows = sweep.run_on(client, spec, served=served)
    finally:
        client.close()
        cluster.close()
    return len(rows) / (time.monotonic() - t1), t1 - t0, len(rows)


def figures(repeats, draws):
    from tandem_tools.bench.core import hil_rate
    print("callgrind: the instructions of a transport run's cycle ...", flush=True)
    sh = cycle_shares()
    print(f"wall clock: transport in process and over the hub ({repeats} interleaved runs) ...", flush=True)
    rates = {"inproc": [], "hub": []}
    for _ in range(repeats):
        for b in rates:
            rates[b].append(hil_rate(b))
    cps = {b: statistics.median([x[0] for x in v]) for b, v in rates.items()}
    rt = {b: statistics.median([x[1] for x in v]) for b, v in rates.items()}
    print(f"sweep: {draws} envelope testbeds on 1 and 2 workers, served and spawned ({repeats} interleaved) ...",
          flush=True)
    sw = {(w, s): [] for w in (1, 2) for s in (True, False)}
    start = {1: [], 2: []}
    n_runs = 0
    for _ in range(repeats):
        for (w, s), v in sw.items():
            rate, up, n_runs = sweep_rate(w, s, draws)
            v.append(rate)
            start[w].append(up)
    swm = {k: statistics.median(v) for k, v in sw.items()}
    up = {w: statistics.median(v) for w, v in start.items()}
    return dict(sh=sh, cps=cps, rt=rt, swm=swm, up=up, n_runs=n_runs, draws=draws)


def table(f):
    sh, cps, rt, swm, up = f["sh"], f["cps"], f["rt"], f["swm"], f["up"]
    per = {k: sh[k] / sh["cycles"] for k in ("run", "plant", "ode")}
    return [
        f"| lock-step HIL, `transport` ({sh['cycles']} cycles, 2 physics substeps each), callgrind | instructions "
        "per cycle | share of the cycle |",
        "|---|---|---|",
        f"| the whole cycle (host, bus, controller, physics, judges, record) | {per['run']:.0f} | 100 % |",
        f"| the plant's step (ODE's world step, contacts, carriages, drives) | {per['plant']:.0f} | "
        f"{100 * per['plant'] / per['run']:.1f} % |",
        f"| ODE's `dWorldStep` alone | {per['ode']:.0f} | {100 * per['ode'] / per['run']:.1f} % |",
        f"| the cycle against the plant's step alone | {per['run'] / per['plant']:.2f} x | |",
        "",
        "| lock-step HIL (`transport`), wall clock | inproc | hub (separate firmware process) | inproc / hub |",
        "|---|---|---|---|",
        f"| cycles per wall-second | {cps['inproc']:.0f} | {cps['hub']:.0f} | {cps['inproc'] / cps['hub']:.2f} |",
        f"| simulated seconds per wall-second (x real time) | {rt['inproc']:.1f} | {rt['hub']:.1f} | |",
        "",
        f"| `./tandem sweep` (envelope spec, {f['draws']} testbeds, {f['n_runs']} runs), runs per wall-second | 1 worker | "
        "2 workers | 2 / 1 |",
        "|---|---|---|---|",
        f"| each run on the worker's kept `tandem_hil serve` | {swm[(1, True)]:.1f} | {swm[(2, True)]:.1f} | "
        f"{swm[(2, True)] / swm[(1, True)]:.2f} |",
        f"| a `tandem_hil` process per run | {swm[(1, False)]:.1f} | {swm[(2, False)]:.1f} | "
        f"{swm[(2, False)] / swm[(1, False)]:.2f} |",
        f"| served / a process per run | {swm[(1, True)] / swm[(1, False)]:.2f} | "
        f"{swm[(2, True)] / swm[(2, False)]:.2f} | |",
        f"| the local cluster's start-up, once per sweep (s) | {up[1]:.2f} | {up[2]:.2f} | |",
    ]


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m tandem_tools.bench.hil", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=3, help="interleaved repeats of each wall-clock figure (3)")
    ap.add_argument("--draws", type=int, default=24, help="testbeds of the envelope spec per sweep (24)")
    a = ap.parse_args(argv)
    if a.repeats < 1 or a.draws < 1:
        ap.error("--repeats and --draws take 1 or more")
    f = figures(a.repeats, a.draws)
    print()
    print("\n".join(table(f)))


if __name__ == "__main__":
    main()
