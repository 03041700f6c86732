"""The calibration's accuracy and the honesty of its sigma, measured: a
recording (identify or transport) on each of the testbeds the calibration is
held to (offnominal.TESTBEDS) x seeds, fitted by tandem_calibrate, every value
against the plant's truth. An identify recording too short to pin a value to
the precision a calibration is held to is recorded again 1.5 times as long
as the fit asks for (record_longer_for_bound), as a user told so would.

  python -m tandem_tools.bench.accuracy identify [--seeds 5] [--method ee] [--set plant.substeps=8]

Prints, per recording kind: values given and refused by name, how many lie
within the bounds (identify: offnominal.HELD_TO; transport: k 1 %, W and M
3 %), how many have the truth inside +-2 sigma, and each miss.
"""
import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from tandem_tools import paths
from tandem_tools.offnominal import HELD_TO, TESTBEDS, sets, truth_values

FROM_TRANSPORT = {"k": 0.01, "W": 0.03, "M": 0.03}  # only these are asked of a recording with nothing designed


def record(kind, bed, seed, log, extra):
    p = subprocess.run([str(paths.HIL), "run", str(paths.ROOT / "hil" / "scenarios" / f"{kind}.scn"), "--bus",
                        "inproc", "--seed", str(seed), *sets(bed), *extra, "--log", str(log), "--quiet"],
                       capture_output=True, text=True, timeout=1800)
    if p.returncode not in (0, 1):
        raise SystemExit(f"accuracy: the {kind} run failed ({p.returncode}): {p.stderr.strip()[-300:]}")


def fit(log, method):
    p = subprocess.run([str(paths.CALIBRATE), str(log), "--json", "-", "--quiet", "--method", method],
                       capture_output=True, text=True, timeout=1800)
    if p.returncode not in (0, 1) or "{" not in p.stdout:  # 1: some not identified (named)
        raise SystemExit(f"accuracy: tandem_calibrate failed on {log}: {p.stderr.strip()[-300:]}")
    return json.loads(p.stdout[p.stdout.index("{"):])


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m tandem_tools.bench.accuracy", description=__doc__.split("\n\n")[0])
    ap.add_argument("kind", choices=("identify", "transport"))
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--method", choices=("ee", "oe"), default="ee")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="beside each testbed's own")
    a = ap.parse_args(argv)
    extra = [x for s in a.set for x in ("--set", s)]
    n = given = inside = covered = 0
    misses, longer_runs = [], []
    with tempfile.TemporaryDirectory() as d:
        for name, bed in TESTBEDS.items():
            for seed in range(1, a.seeds + 1):
                log = Path(d) / f"{name}-{seed}.lcm"
                record(a.kind, bed, seed, log, extra)
                j = fit(log, a.method)
                longer = max((e.get("record_longer_for_bound", 0) for e in j["parameters"].values()), default=0)
                if a.kind == "identify" and longer > 1:
                    hold = round(1.5 * longer * 20)  # identify holds 20 s by default
                    longer_runs.append(f"{name} {seed}: {hold} s")
                    record(a.kind, bed, seed, log, extra + ["--set", f"scenario.hold={hold}"])
                    j = fit(log, a.method)
                for key, truth in truth_values(bed, base={}).items():
                    e, kind = j["parameters"][key], key.split(".")[1].rstrip("12")
                    n += 1
                    if not e["identified"]:
                        continue
                    given += 1
                    bound = HELD_TO[kind] if a.kind == "identify" else FROM_TRANSPORT.get(kind)
                    ok = bound is None or abs(e["value"] / truth - 1) <= bound
                    z = (e["value"] - truth) / e["sigma"]
                    inside += ok
                    covered += abs(z) <= 2
                    if not ok or abs(z) > 2:
                        off = 100 * (e["value"] / truth - 1)
                        misses.append(f"{name} {seed} {key[6:]} {off:+.2f} % ({z:+.1f} sigma)")
                print(f"accuracy: {name} seed {seed} done", file=sys.stderr, flush=True)
    print(f"{a.kind} ({a.method}, {len(TESTBEDS)} testbeds x {a.seeds} seeds): {n} values, {given} given, "
          f"{n - given} refused by name; within the bounds {inside} of {given}; the truth inside +-2 sigma "
          f"{covered} of {given} ({100 * covered / max(given, 1):.0f} %)")
    if longer_runs:
        print("recorded again as long as the fit asked (x 1.5): " + "; ".join(longer_runs))
    for m in misses:
        print("  " + m)


if __name__ == "__main__":
    main()
