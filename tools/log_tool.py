#!/usr/bin/env python3
"""./tandem log: what is in a Tandem LCM log (a HIL run's --log, or a bench's).

  ./tandem log info LOG [--json]
        channels, their types (the project's, told by fingerprint; others
        named unknown), counts, rates, first and last time, gaps, sizes; the
        run's parameters and events; damage, with its offset
  ./tandem log show LOG CHANNEL [--fields a,b] [--from T] [--to T] [--limit N]
        the channel's messages as a table (T in seconds of the log's time)
  ./tandem log csv LOG CHANNEL [-o FILE] [--fields a,b] [--from T] [--to T]
        the same as CSV, a header row with the units (to stdout without -o)
  ./tandem log plot LOG [--out DIR]
        the picture of the run (DIR/LOG-name.png, default beside the log):
        payload and target, tracking error, forces and the squeeze, pad
        normal forces against friction's need, currents against the limit,
        the controller's modes as bands
  ./tandem log spy [--lcm-url URL]
        lcm-spy (a window) with the project's types, so it decodes Tandem's
        channels live (a run's --lcm-url, can2lcm); the Java types are built
        on first use, and a JDK installed where none is
  ./tandem log spy LOG
        headless: every event of LOG decoded through lcm-spy's own type
        database, counted per channel (exit 1 if any did not decode)
  ./tandem log watch [--lcm-url URL] [--duration S] [--quiet-exit S] [--json-out F]
        live LCM once a second: per channel the messages and their rate, the
        latest values that say where the run is; every event as it comes
  ./tandem log mcap LOG [-o FILE]
        every channel as MCAP (JSON messages, a JSON Schema per type with the
        units as descriptions), which Foxglove and PlotJuggler open; the log's
        time as the messages' time (default LOG with .mcap)

A damaged log is read as far as it can be: each damaged place is named with
its byte offset, and reading resumes at the next event. Exit: 0 done (info
also on a damaged log: the damage is what it reports); 2 bad input, a log
with nothing readable, or (show, csv, plot, mcap) a damaged one: what could
be read is given, then the damage in one line.
"""
import argparse
import csv
import io
import json
import os
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from tandem_tools import lcmfile  # noqa: E402

US = 1e-6


def decoded(log):
    """[(event, type or None, message or None)]: the project's types by fingerprint"""
    kinds = lcmfile.types()
    out = []
    for ev in log.events:
        t = kinds.get(ev.data[:8])
        m = None
        if t is not None:
            try:
                m = t.decode(ev.data)
            except Exception:  # a message whose body does not match its type: damage, not a crash
                t, m = None, None
        out.append((ev, t, m))
    return out


def scan(path):
    """the header scan of build/host/tandem_lcm_scan (one pass in C++, nothing decoded), as a dict"""
    exe = Path(os.environ.get("TANDEM_BUILD", lcmfile.ROOT / "build")) / "host" / "tandem_lcm_scan"
    if not exe.exists():
        raise SystemExit(f"log: {exe} is not built (./tandem build)")
    p = subprocess.run([str(exe), path, "--keep", "TANDEM_PARAMS", "--keep", "TANDEM_EVENT"], capture_output=True,
                       text=True)
    if p.returncode != 0:
        raise SystemExit("log: " + p.stderr.strip().removeprefix("tandem_lcm_scan: "))
    return json.loads(p.stdout)


def kept(path, channel, scanned, kinds):
    """the decoded messages of a channel the scan kept the places of (those that decode)"""
    out = []
    with open(path, "rb") as f:
        for offset, size in scanned["channels"].get(channel, {}).get("kept", []):
            f.seek(offset)
            data = f.read(size)
            t = kinds.get(data[:8])
            try:
                out.append(t.decode(data))
            except Exception:  # not the project's type, or a body that does not match it: left out
                pass
    return out


def info(path):
    """what the log holds: the scan's figures with the types named, the parameters and events decoded"""
    sc = scan(path)
    if not sc["events"]:
        if sc["damage"] and sc["damage"][0]["offset"] == 0:
            raise SystemExit(f"log: '{path}' " + lcmfile.what_starts(path))
        raise SystemExit(f"log: nothing readable in '{path}'" + (f" ({sc['damage'][0]['what']})" if sc["damage"]
                                                                 else " (the file is empty)"))
    kinds = lcmfile.types()
    chans = {}
    for ch, c in sorted(sc["channels"].items()):
        t = kinds.get(bytes.fromhex(c["fingerprint"]))
        span = (c["last_us"] - c["first_us"]) * US
        chans[ch] = {"type": t.__name__ if t else "unknown", "count": c["count"], "bytes": c["bytes"],
                     "first_s": c["first_us"] * US, "last_s": c["last_us"] * US,
                     "rate_hz": (c["count"] - 1) / span if c["count"] > 1 and span > 0 else None,
                     "largest_gap_s": c["largest_gap_us"] * US, "gaps": c["gaps"]}
        if c["other_types"]:
            chans[ch]["other_types"] = c["other_types"]
    res = {"log": path, "bytes": sc["bytes"], "events": sc["events"], "channels": chans, "damage": sc["damage"]}
    params = kept(path, "TANDEM_PARAMS", sc, kinds)
    if params:
        p = dict(zip(params[0].names, params[0].values))
        res["parameters"] = {"count": len(p), "scenario": {k: v for k, v in p.items() if k.startswith("scenario.")}}
    evs = kept(path, "TANDEM_EVENT", sc, kinds)
    if evs:
        counts = {}
        for e in evs:
            counts[e.kind] = counts.get(e.kind, 0) + 1
        res["events_by_kind"] = counts
        res["event_lines"] = [f"{e.utime * US:8.3f} s  {e.kind:<9} {e.text}" for e in evs[:40]]
    return res


def print_info(res):
    print(f"{res['log']}: {res['bytes']} bytes, {res['events']} events")
    print(f"  {'channel':<14} {'type':<13} {'count':>7} {'rate':>9} {'first':>9} {'last':>9} {'gaps':>5} {'bytes':>9}")
    for ch, c in res["channels"].items():
        rate = f"{c['rate_hz']:.1f} Hz" if c["rate_hz"] else "-"
        print(f"  {ch:<14} {c['type']:<13} {c['count']:7d} {rate:>9} {c['first_s']:8.3f}s {c['last_s']:8.3f}s "
              f"{c['gaps']:5d} {c['bytes']:9d}" + (f"  ({c['other_types']} of another type)" if "other_types" in c
                                                  else ""))
    if "parameters" in res:
        sc = ", ".join(f"{k[9:]}={v:g}" for k, v in res["parameters"]["scenario"].items())
        print(f"  parameters: {res['parameters']['count']} ({sc})")
    if "events_by_kind" in res:
        print("  events: " + ", ".join(f"{n} {k}" for k, n in res["events_by_kind"].items()))
        for line in res["event_lines"]:
            print(f"    {line}")
        if sum(res["events_by_kind"].values()) > len(res["event_lines"]):
            print(f"    ... (./tandem log show LOG TANDEM_EVENT --limit 0 lists them all)")
    for d in res["damage"]:
        print(f"  DAMAGED at byte {d['offset']}: {d['what']}")


def columns(t, fields):
    """the numeric fields of type t (in its order), or those asked for, each checked"""
    avail = [f for f in t.__slots__ if f not in ("names", "values", "data")]
    if not fields:
        return avail
    bad = [f for f in fields if f not in t.__slots__]
    if bad:
        raise SystemExit(f"log: {t.__name__} has no field {', '.join(bad)}; it has {', '.join(avail)}")
    return fields


def table(rows, channel, fields, t_from, t_to):
    """(header with units, [row]) of one channel's messages between the times"""
    sel = [(ev, t, m) for ev, t, m in rows if ev.channel == channel]
    if not sel:
        known = sorted({ev.channel for ev, _, _ in rows})
        raise SystemExit(f"log: no channel '{channel}' in the log; it has {', '.join(known) or 'none'}")
    t = sel[0][1]
    if t is None:
        raise SystemExit(f"log: '{channel}' holds messages of a type this project does not know")
    cols = columns(t, fields)
    units = lcmfile.units()
    head = ["t [s]"] + [f"{c} [{units[(t.__name__, c)]}]" if (t.__name__, c) in units else c for c in cols]
    out = []
    for ev, _, m in sel:
        ts = ev.timestamp * US
        if (t_from is not None and ts < t_from) or (t_to is not None and ts > t_to) or m is None:
            continue
        vals = []
        for c in cols:
            v = getattr(m, c)
            vals.append(v.hex() if isinstance(v, (bytes, bytearray)) else v)
        out.append([ts] + vals)
    return head, out


def fmt(v):
    if isinstance(v, float):
        return f"{v:.9g}"
    return str(v)


def spy(a):
    from tandem_tools import lcmjava
    if not a.log:
        lcmjava.spy(a.lcm_url)  # does not return
    if not Path(a.log).is_file():
        raise SystemExit(f"log: no file '{a.log}'")
    sc = scan(a.log)  # the damage, which lcm's Java reader would pass over without a word
    if not sc["events"]:
        raise SystemExit(f"log spy: nothing readable in '{a.log}'" +
                         (f" ({sc['damage'][0]['what']})" if sc["damage"] else " (the file is empty)"))
    lcmjava.build()
    rc, out, err = lcmjava.decode_log(a.log)
    if rc not in (0, 1):
        raise SystemExit(f"log spy: the decoder failed: {err.strip().splitlines()[-1] if err.strip() else rc}")
    print(f"  {'channel':<14} {'events':>8} {'decoded':>8}  type (lcm-spy's)")
    for line in out.splitlines():
        w = line.split()
        if w[0] == "channel":
            print(f"  {w[1]:<14} {w[2]:>8} {w[3]:>8}  {w[4]}")
        elif w[0] == "total":
            print(f"  {'total':<14} {w[1]:>8} {w[2]:>8}")
    for d in sc["damage"]:
        print(f"log spy: {a.log} is damaged at byte {d['offset']}: {d['what']} (lcm-spy's reader stops or skips "
              "there; the counts above are what it read)", file=sys.stderr)
    return 2 if sc["damage"] else rc


def main():
    ap = argparse.ArgumentParser(prog="./tandem log", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=__doc__.split("\n\n", 1)[1])
    ap.add_argument("what", choices=["info", "show", "csv", "plot", "mcap", "spy", "watch"])
    ap.add_argument("log", nargs="?")
    ap.add_argument("channel", nargs="?")
    ap.add_argument("--json", action="store_true", help="info: as JSON")
    ap.add_argument("--fields", help="show, csv: these fields only (comma-separated)")
    ap.add_argument("--from", dest="t_from", type=float, help="show, csv: from this time [s]")
    ap.add_argument("--to", dest="t_to", type=float, help="show, csv: up to this time [s]")
    ap.add_argument("--limit", type=int, default=50, help="show: at most this many rows (50; 0: all)")
    ap.add_argument("-o", "--out", help="csv: write here instead of stdout; mcap: the file (LOG with .mcap); "
                    "plot: the folder (the log's)")
    ap.add_argument("--lcm-url", help="spy, watch: listen here (default: LCM's own)")
    ap.add_argument("--duration", type=float, help="watch: stop after this many seconds")
    ap.add_argument("--quiet-exit", type=float, help="watch: stop once nothing has come for this many seconds")
    ap.add_argument("--json-out", help="watch: write {channel: messages heard} here at the end")
    a = ap.parse_args()
    if a.what == "watch" and (a.log or a.channel):
        ap.error("watch listens live and takes no LOG (./tandem log info LOG reads a file)")
    if a.what == "spy" and a.log and a.lcm_url:
        ap.error("spy LOG decodes a file; --lcm-url is for the live window (spy without a LOG)")
    if a.what in ("info", "plot", "mcap", "spy") and a.channel:
        ap.error(f"{a.what} takes no CHANNEL (only show and csv do)")
    if a.what == "spy":
        return spy(a)
    if a.what == "watch":
        from tandem_tools import lcmwatch
        for opt in ("duration", "quiet_exit"):
            if getattr(a, opt) is not None and not getattr(a, opt) > 0:
                ap.error(f"--{opt.replace('_', '-')} takes a positive number of seconds")
        lcmwatch.watch(a.lcm_url, a.duration, a.quiet_exit, a.json_out)
        return 0
    if not a.log:
        ap.error(f"{a.what} needs a LOG")
    if a.what in ("show", "csv") and not a.channel:
        ap.error(f"{a.what} needs a CHANNEL (./tandem log info LOG lists them)")
    if not Path(a.log).exists():
        raise SystemExit(f"log: no file '{a.log}'")
    if a.what == "info":  # from the headers alone (a GiB log in seconds); the few summarised messages decoded
        res = info(a.log)
        print(json.dumps(res, indent=2)) if a.json else print_info(res)
        return 0
    try:
        log = lcmfile.read(a.log)
    except (ValueError, OSError) as e:
        raise SystemExit(f"log: {e}")
    rows = decoded(log)
    if not log.events:
        raise SystemExit(f"log: nothing readable in '{a.log}'" + (f" ({log.damage[0].what})" if log.damage else ""))
    damaged = 2 if log.damage else 0
    if a.what == "plot":
        from tandem_tools import runplot
        folder = Path(a.out) if a.out else Path(a.log).resolve().parent
        try:
            folder.mkdir(parents=True, exist_ok=True)
            png = runplot.plot(a.log, str(folder / (Path(a.log).stem + ".png")))
        except ValueError as e:
            raise SystemExit(f"log: {e}")
        except OSError as e:
            raise SystemExit(f"log: cannot write into '{folder}': {e.strerror}")
        print(f"log: {png}", file=sys.stderr)
        return damaged
    if a.what == "mcap":
        from tandem_tools import mcapout
        out = a.out or str(Path(a.log).with_suffix(".mcap"))
        try:
            counts = mcapout.write(out, rows, lcmfile.units())
        except OSError as e:
            raise SystemExit(f"log: cannot write '{out}': {e.strerror}")
        for d in log.damage:
            print(f"log: {a.log} is damaged at byte {d.offset}: {d.what}", file=sys.stderr)
        print(f"log: {sum(counts.values())} messages on {len(counts)} channels to {out}", file=sys.stderr)
        return damaged
    fields = [f.strip() for f in a.fields.split(",")] if a.fields else None
    head, data = table(rows, a.channel, fields, a.t_from, a.t_to)
    for d in log.damage:
        print(f"log: {a.log} is damaged at byte {d.offset}: {d.what}", file=sys.stderr)
    if a.what == "csv":
        if a.out:
            try:
                f = open(a.out, "w", newline="")
            except OSError as e:
                raise SystemExit(f"log: cannot write '{a.out}': {e.strerror}")
        else:
            f = io.TextIOWrapper(sys.stdout.buffer, newline="", write_through=True)
        w = csv.writer(f)
        w.writerow(head)
        w.writerows([[fmt(v) for v in r] for r in data])
        f.flush()
        if a.out:
            f.close()
            print(f"log: {len(data)} rows of {a.channel} to {a.out}", file=sys.stderr)
        return damaged
    shown = data if a.limit == 0 else data[:a.limit]
    widths = [max(len(h), *(len(fmt(r[k])) for r in shown)) if shown else len(h) for k, h in enumerate(head)]
    print("  ".join(h.rjust(wd) for h, wd in zip(head, widths)))
    for r in shown:
        print("  ".join(fmt(v).rjust(wd) for v, wd in zip(r, widths)))
    if len(shown) < len(data):
        print(f"... {len(data) - len(shown)} more rows (--limit 0 shows all, ./tandem log csv writes them)")
    return damaged


if __name__ == "__main__":
    from tandem_tools import cli
    cli.run(main)
