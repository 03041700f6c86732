"""The controller's Cortex-M4 image in the closed loop (BENCHMARKS.md): `python -m tandem_tools.bench.pil`.

`transport` in lock-step with --controller qemu (QEMU's mps2-an386 under -icount shift=0, the image's bus
SLCAN in Ethernet frames on its LAN9118), both numeric builds, side by side in one run. The image sums the SysTick counts its
frame handling takes per cycle (the step among them, the host requests' cycles whole), 40 instructions a
count (measured by the image on a loop of known length); the report's node_instructions give the mean, p50,
p99 and largest, printed here with the time at 170 MHz and CPI 1.5 as the rest of BENCHMARKS.md has it, and
the wall clock a run took. Instruction counts do not depend on the machine's load; the wall clock does.
Then `transport` and `step-force` in real time (--realtime: the HIL the SYNC master on the wall clock, QEMU at
the host's pace, the node on its own SysTick): the report's timing, SYNC jitter and the command latency (SYNC
to DRIVE_CMD) as p50/p99/max, and the cycles that overran their period or missed their deadline.
"""
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from tandem_tools import paths

US_PER_INSTR = 1.5 / 170.0  # CPI 1.5 at 170 MHz


def run_report(rep, kind, numeric, *extra):
    """one HIL run with the image in the loop: its JSON report, or None (said on stderr) where it wrote none"""
    r = subprocess.run([str(paths.HIL), "run", str(paths.SCENARIOS / f"{kind}.scn"), "--controller", "qemu",
                        "--numeric", numeric, *extra, "--quiet", "--json", str(rep)], capture_output=True, text=True)
    if not rep.exists():
        print(f"{numeric} {kind}: no report (exit {r.returncode}): {r.stderr.strip()[:300]}", file=sys.stderr)
        return None
    return json.loads(rep.read_text())


def main():
    print("transport, lock-step, --controller qemu (mps2-an386, -icount shift=0)")
    print(f"{'build':6} {'cycles':>7} {'mean':>7} {'p50':>7} {'p99':>7} {'max':>7}  instructions a cycle  "
          f"{'max at 170 MHz':>14} {'wall s':>7}")
    with tempfile.TemporaryDirectory() as d:
        for numeric in ("float", "fixed"):
            b = subprocess.run([str(paths.TANDEM), "build", "--target", "an386", "--numeric", numeric],
                               capture_output=True, text=True)
            if b.returncode != 0:
                print(b.stdout + b.stderr, file=sys.stderr)
                return 1
            rep = Path(d) / f"{numeric}.json"
            j = run_report(rep, "transport", numeric)
            if j is None:
                return 1
            ni = j["node_instructions"]
            if ni is None:
                print(f"{numeric}: the image wrote no instruction counts (pil.cost)", file=sys.stderr)
                return 1
            print(f"{numeric:6} {ni['cycles']:7d} {ni['mean']:7.0f} {ni['p50']:7.0f} {ni['p99']:7.0f} "
                  f"{ni['max']:7.0f}  {'':20}  {ni['max'] * US_PER_INSTR:11.1f} us {j['wall_s']:7.2f}"
                  f"  ({'PASSED' if j['passed'] else 'FAILED'})")
        print("\nreal time (--realtime), --controller qemu (mps2-an386 at the host's pace)")
        print(f"{'run':22} {'SYNC jitter us p50/p99/max':>27} {'command latency us p50/p99/max':>31} "
              f"{'overran':>8} {'missed':>7}")
        for numeric in ("float", "fixed"):
            for kind in ("transport", "step-force"):
                rep = Path(d) / f"rt-{numeric}-{kind}.json"
                j = run_report(rep, kind, numeric, "--realtime")
                if j is None:
                    return 1
                t = j["timing"]
                jit, lat = t["sync_jitter_us"], t["command_latency_us"]
                print(f"{numeric + ' ' + kind:22} {jit['p50']:9.0f}/{jit['p99']:.0f}/{jit['max']:.0f}".ljust(50)
                      + f"{lat['p50']:9.0f}/{lat['p99']:.0f}/{lat['max']:.0f}".ljust(32)
                      + f"{t['overruns']:5d}/{t['cycles']} {j['missed_cycles']:5}"
                      + f"  ({'PASSED' if j['passed'] else 'FAILED'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
