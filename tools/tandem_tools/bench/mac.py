"""The MAC's cost on the emulated Cortex-M4 (BENCHMARKS.md): `python -m tandem_tools.bench.mac`.

For each numeric build, a `transport` run's inputs are replayed on QEMU's mps2-an386 under -icount
(./tandem target-replay --keep). The step of the cycle after a heartbeat sends its HB_CTRL_MAC (one CMAC of
one block); the cycle before the heartbeat and the one after the MAC send neither: the difference of their
instructions, side by side in one run, is what the heartbeat's MAC costs. Host request cycles (a HOST_CMD_MAC checked, the command taken, HOST_REPLY
and HOST_REPLY_MAC sent) are listed whole. Instruction counts do not depend on the machine's load.
"""
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from tandem_tools import paths
from tandem_tools.commands.target_replay import costs, frames_per_cycle

HB, HB_MAC, REPLY_MAC = 0x701, 0x709, 0x581  # tandem.dbc


def measure(numeric, d):
    log, keep = Path(d) / f"{numeric}.lcm", Path(d) / numeric
    subprocess.run([str(paths.HIL), "run", str(paths.SCENARIOS / "transport.scn"), "--numeric", numeric, "--log",
                    str(log), "--quiet", "--bus", "inproc"], check=True, capture_output=True)
    subprocess.run([sys.executable, "-m", "tandem_tools", "target-replay", str(log), "--numeric", numeric, "--keep",
                    str(keep)], check=True, capture_output=True)
    per_count, cost = costs(keep / "replay.cost")
    frames = frames_per_cycle(keep / "replay.frames")
    scale = 1.0 / per_count
    # the MAC frame of a periodic heartbeat goes out with the step of the cycle after the heartbeat's
    hb = [k for k, f in enumerate(frames) if any(i == HB_MAC for i, _ in f) and not any(i == HB for i, _ in f)]

    def plain(k):  # a cycle with neither a heartbeat nor its MAC, nor a request or a check slice
        return 0 <= k < len(cost) and not cost[k][2] and not cost[k][1] and \
            not any(i in (HB, HB_MAC) for i, _ in frames[k])
    # against the cycle before the heartbeat's and the one after the MAC's
    extra = [(cost[k][0] - (cost[k - 2][0] + cost[k + 1][0]) / 2) * scale for k in hb
             if not cost[k][2] and not cost[k][1] and plain(k - 2) and plain(k + 1)]
    req = [(c + h) * scale for (c, h, chk), f in zip(cost, frames) if h and any(i == REPLY_MAC for i, _ in f)]
    return {"heartbeats": len(extra), "hb_mac": statistics.median(extra) if extra else float("nan"),
            "requests": len(req), "request_max": max(req, default=0.0), "cycles": len(cost)}


def main():
    with tempfile.TemporaryDirectory() as d:
        for numeric in ("float", "fixed"):
            subprocess.run([str(paths.TANDEM), "build", "--target", "an386", "--numeric", numeric], check=True,
                           capture_output=True)
            r = measure(numeric, d)
            print(f"{numeric}: a heartbeat's MAC {r['hb_mac']:.0f} instructions (median over {r['heartbeats']} "
                  f"heartbeat cycles against their neighbours), {r['hb_mac'] / 100:.1f} per cycle at 10 Hz; "
                  f"{r['requests']} host request cycles, the largest {r['request_max']:.0f} instructions whole "
                  f"({r['cycles']} cycles)", flush=True)


if __name__ == "__main__":
    main()
