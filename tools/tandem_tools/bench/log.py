"""`./tandem log info` on a 1 GiB log, side by side with a plain loop over
lcm.EventLog (lcm's own reader, in C) that counts the events per channel,
the least any summary of a log must do. The log is a transport run's, repeated
with its times shifted so that it reads as one long run.
"""
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from tandem_tools import lcmfile, paths


def make_log(path, target_bytes):
    """a log of about target_bytes: one transport run, copied with its times (and event numbers) moved on"""
    with tempfile.TemporaryDirectory() as d:
        one = Path(d) / "one.lcm"
        subprocess.run([str(paths.HIL), "run", str(paths.SCENARIOS / "transport.scn"),
                        "--quiet", "--log", str(one)], check=True, capture_output=True)
        log = lcmfile.read(one)
        blob = np.frombuffer(one.read_bytes(), dtype=np.uint8)
    offs = np.array([e.offset for e in log.events], dtype=np.int64)
    stamps = np.array([e.timestamp for e in log.events], dtype=np.int64)
    span = int(stamps.max() - stamps.min()) + 1000
    number_at = offs[:, None] + 4 + np.arange(8)  # the event number, then the timestamp: big-endian int64s
    stamp_at = offs[:, None] + 12 + np.arange(8)
    copies = max(1, target_bytes // len(blob))
    with open(path, "wb") as f:
        for k in range(copies):
            b = blob.copy()
            b[number_at] = (np.arange(len(offs), dtype=np.int64) + k * len(offs)).astype(">i8").view(np.uint8).reshape(-1, 8)
            b[stamp_at] = (stamps + k * span).astype(">i8").view(np.uint8).reshape(-1, 8)
            f.write(b.tobytes())
    return copies * len(offs)


def plain_eventlog(path):
    import lcm
    counts = {}
    for ev in lcm.EventLog(str(path), "r"):
        counts[ev.channel] = counts.get(ev.channel, 0) + 1
    return counts


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def figures(repeats=3, gib=1.0):
    with tempfile.TemporaryDirectory() as d:
        big = Path(d) / "big.lcm"
        events = make_log(big, int(gib * (1 << 30)))
        size = big.stat().st_size
        info_cmd = [sys.executable, "-m", "tandem_tools", "log", "info", str(big), "--json", "-"]
        t_info, t_plain = [], []
        for _ in range(repeats):  # interleaved; the file is in the page cache for both after the first read
            subprocess.run(["cat", str(big)], stdout=subprocess.DEVNULL, check=True)
            dt, p = timed(lambda: subprocess.run(info_cmd, capture_output=True, text=True, check=True))
            t_info.append(dt)
            dt, counts = timed(lambda: plain_eventlog(big))
            t_plain.append(dt)
    return {"bytes": size, "events": events, "info_s": statistics.median(t_info),
            "plain_s": statistics.median(t_plain), "repeats": repeats, "counted": sum(counts.values())}


def table(f):
    return [
        f"| reading a {f['bytes'] / (1 << 30):.2f} GiB log ({f['events']} events) | wall clock | events per second |",
        "|---|---|---|",
        f"| `./tandem log info LOG --json -` (the whole summary, Python start included) | {f['info_s']:.2f} s | "
        f"{f['events'] / f['info_s'] / 1e6:.1f} M |",
        f"| a plain loop over `lcm.EventLog` counting the events per channel | {f['plain_s']:.2f} s | "
        f"{f['events'] / f['plain_s'] / 1e6:.1f} M |",
        f"| ratio (plain loop / `log info`) | {f['plain_s'] / f['info_s']:.1f}x | |",
    ]
