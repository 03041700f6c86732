"""The controller's Cortex-M4 image in the closed loop (BENCHMARKS.md): `python -m tandem_tools.bench.pil`.

`transport` in lock-step with --controller qemu (QEMU's mps2-an386 under -icount shift=0, the image's bus an
SLCAN link on UART0), both numeric builds, side by side in one run. The image sums the SysTick counts its
frame handling takes per cycle (the step among them, the host requests' cycles whole), 40 instructions a
count (measured by the image on a loop of known length); the report's node_instructions give the mean, p50,
p99 and largest, printed here with the time at 170 MHz and CPI 1.5 as the rest of BENCHMARKS.md has it, and
the wall clock a run took (the emulated UART moves one byte per QEMU main-loop pass: the link, not the core,
sets the pace). Instruction counts do not depend on the machine's load; the wall clock does.
"""
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from tandem_tools import paths

US_PER_INSTR = 1.5 / 170.0  # CPI 1.5 at 170 MHz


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
            subprocess.run([str(paths.HIL), "run", str(paths.SCENARIOS / "transport.scn"), "--controller", "qemu",
                            "--numeric", numeric, "--quiet", "--json", str(rep)], capture_output=True)
            j = json.loads(rep.read_text())
            ni = j["node_instructions"]
            print(f"{numeric:6} {ni['cycles']:7d} {ni['mean']:7.0f} {ni['p50']:7.0f} {ni['p99']:7.0f} "
                  f"{ni['max']:7.0f}  {'':20}  {ni['max'] * US_PER_INSTR:11.1f} us {j['wall_s']:7.2f}"
                  f"  ({'PASSED' if j['passed'] else 'FAILED'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
