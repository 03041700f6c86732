"""The HIL as the bus's SYNC master on the wall clock (BENCHMARKS.md): `python -m tandem_tools.bench.realtime`.

`transport` with --realtime on a loopback hub, N times each way, side by side in one run: the controller the
HIL spawns (it inherits the HIL's scheduling class), and an external one started by hand (the board's stand-in,
here under SCHED_FIFO 30 where permitted). Each run's report gives, per cycle, the SYNC period's jitter (|period -
1 ms|), the controller's command latency (SYNC out to DRIVE_CMD in, through the hub both ways), the plant
step's time, and the cycles that overran their 1 ms; this prints each run's p50 / p99 / max and the median over
runs. Wall-clock figures: they depend on the machine and its load (the uptime load average is printed).
"""
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from tandem_tools import paths

RUNS = int(os.environ.get("RUNS", "3"))


def hub():
    p = subprocess.Popen([str(paths.BUILD / "host" / "tandem_hub"), "--port", "0"], stdout=subprocess.PIPE, text=True)
    port = re.search(r":(\d+)$", p.stdout.readline().strip()).group(1)
    return p, f"hub:127.0.0.1:{port}"


def run(d, name, *args):
    rep = Path(d) / f"{name}.json"
    subprocess.run([str(paths.HIL), "run", str(paths.SCENARIOS / "transport.scn"), "--realtime", "--quiet",
                    "--json", str(rep), *args], capture_output=True)
    return json.loads(rep.read_text())


def main():
    fifo = ["chrt", "-f", "30"] if subprocess.run(["chrt", "-f", "30", "true"]).returncode == 0 else []
    print(f"load average {os.getloadavg()[0]:.2f}; {RUNS} runs each way, transport --realtime on a loopback hub")
    rows = {"spawned": [], "external": []}
    with tempfile.TemporaryDirectory() as d:
        for k in range(RUNS):
            rows["spawned"].append(run(d, f"s{k}", "--bus", "hub"))
            h, url = hub()
            fw = subprocess.Popen([*fifo, str(paths.BUILD / "firmware" / "tandem_fw_float"), "--bus", url])
            try:
                rows["external"].append(run(d, f"e{k}", "--controller", "external", "--bus", url))
            finally:
                fw.terminate()
                fw.wait()
                h.terminate()
                h.wait()
    print(f"{'controller':10} {'passed':>6} {'SYNC jitter p50/p99/max us':>27} {'cmd latency p50/p99/max us':>27} "
          f"{'step p50/p99 us':>16} {'overran':>8}")
    for who, reps in rows.items():
        for r in reps:
            t = r["timing"]
            j, c, s = t["sync_jitter_us"], t["command_latency_us"], t["step_us"]
            print(f"{who:10} {str(r['passed']):>6} {j['p50']:8.0f} {j['p99']:8.0f} {j['max']:8.0f}  "
                  f"{c['p50']:8.0f} {c['p99']:8.0f} {c['max']:8.0f}  {s['p50']:7.0f} {s['p99']:7.0f} "
                  f"{t['overruns']:5d}/{t['cycles']}  ({t['scheduling']})")
        med = lambda key, q: statistics.median(r["timing"][key][q] for r in reps)  # noqa: E731
        print(f"{who:10} median: SYNC jitter p99 {med('sync_jitter_us', 'p99'):.0f} us, command latency p99 "
              f"{med('command_latency_us', 'p99'):.0f} us, plant step p99 {med('step_us', 'p99'):.0f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
