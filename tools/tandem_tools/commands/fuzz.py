"""The long fuzzing run: every libFuzzer target for 10^7 executions.

The long fuzzing run: every libFuzzer target of tests/fuzz for N
executions (default 10^7) from its seed corpus, under ASan and UBSan.

Prints executions, time, rate and whether anything was found, as a table for
BENCHMARKS.md. ./tandem test runs the same targets for a few seconds each
(and builds build-fuzz/, which this uses); this is the benchmark-style run.
"""
import json
import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

from tandem_tools import cli, paths

def targets(build):
    """{name: (the fuzzer, its seed corpus)}: the fuzz build's CTest tests labelled "fuzz" (tests/fuzz/CMakeLists.txt
    is the one list)"""
    p = subprocess.run(["ctest", "--test-dir", str(build), "-L", "fuzz", "--show-only=json-v1"], capture_output=True,
                       text=True)
    tests = json.loads(p.stdout).get("tests", []) if p.returncode == 0 and p.stdout.strip() else []
    if not tests:
        raise SystemExit(f"fuzz: no fuzz build in '{build}' (./tandem test makes build-fuzz/)")
    return {t["name"].removeprefix("fuzz_"): (Path(t["command"][-2]), Path(t["command"][-1])) for t in tests}


def run(target, exe, corpus, runs, max_len=4096):
    if not exe.exists():
        raise SystemExit(f"fuzz: {exe} is not built (./tandem test builds build-fuzz/)")
    with tempfile.TemporaryDirectory() as d:
        work = Path(d) / "corpus"
        shutil.copytree(corpus, work)
        t0 = time.monotonic()
        p = subprocess.run([str(exe), f"-runs={runs}", f"-max_len={max_len}", "-print_final_stats=1",
                            f"-artifact_prefix={d}/", str(work)], capture_output=True, text=True)
        dt = time.monotonic() - t0
        execs = int(re.search(r"stat::number_of_executed_units:\s*(\d+)", p.stderr).group(1)) \
            if "number_of_executed_units" in p.stderr else 0
        found = [line for line in p.stderr.splitlines() if "ERROR:" in line or "SUMMARY:" in line]
        return {"target": target, "rc": p.returncode, "execs": execs, "seconds": dt, "found": found,
                "corpus": len(list(work.iterdir()))}


def run_all(a):
    if a.runs < 1:
        raise SystemExit(f"fuzz: --runs takes 1 or more, not {a.runs}")
    have = targets(a.build)
    chosen = [t.strip() for t in a.targets.split(",") if t.strip()] if a.targets else list(have)
    unknown = [t for t in chosen if t not in have]
    if unknown or not chosen:
        raise SystemExit(f"fuzz: unknown target {', '.join(unknown) or '(none)'}; the targets: {', '.join(have)}")
    print("| fuzz target | executions | time | per second | corpus after | found |")
    print("|---|---|---|---|---|---|")
    bad = 0
    for target in chosen:
        r = run(target, *have[target], a.runs)
        bad += r["rc"] != 0
        print(f"| `fuzz_{target}` | {r['execs']} | {r['seconds']:.0f} s | {r['execs'] / r['seconds']:.0f} | "
              f"{r['corpus']} inputs | {'; '.join(r['found']) or 'nothing'} |", flush=True)
    return 1 if bad else 0


def add_parser(sub):
    p = cli.add_parser(sub, "fuzz", __doc__)
    p.add_argument("--runs", type=int, default=10_000_000, help="executions per target (10^7)")
    p.add_argument("--build", default=str(paths.ROOT / "build-fuzz"), metavar="DIR",
                   help="the fuzz build (default build-fuzz, made by ./tandem test)")
    p.add_argument("--targets", help="comma-separated (default: every target of the fuzz build)")
    p.set_defaults(func=run_all)
