"""What a Tandem LCM log holds: channels, tables, CSV, pictures, MCAP.

What is in a Tandem LCM log (a HIL run's --log, a bench's can2lcm), or on
LCM live: its channels, a channel as a table or CSV, the run's picture, MCAP,
lcm-spy's decoding.

A damaged log is read as far as it can be: each damaged place is named with
its byte offset, and reading resumes at the next event. Exit: 0 done (info
also on a damaged log: the damage is what it reports); 2 bad input, a log
with nothing readable, or (show, csv, plot, mcap) a damaged one: what could
be read is given, then the damage in one line.
"""
import csv
import io
import json
import subprocess
import sys
from pathlib import Path

from tandem_tools import cli, lcmfile, paths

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
    exe = paths.BUILD / "host" / "tandem_lcm_scan"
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


def need_file(a):
    if not Path(a.log).exists():
        raise SystemExit(f"log: no file '{a.log}'")


def cmd_info(a):
    """from the headers alone (a GiB log in seconds); the few summarised messages decoded"""
    need_file(a)
    cli.writable(a.json, "--json")
    res = info(a.log)
    if a.json:
        cli.write_json(a.json, res, "log info")
    if a.json != "-":
        print_info(res)
    return 0


def read_rows(a):
    """the log's events decoded, and 2 where it is damaged (what could be read is still given)"""
    need_file(a)
    try:
        log = lcmfile.read(a.log)
    except (ValueError, OSError) as e:
        raise SystemExit(f"log: {e}")
    if not log.events:
        raise SystemExit(f"log: nothing readable in '{a.log}'" + (f" ({log.damage[0].what})" if log.damage else ""))
    return log, decoded(log), 2 if log.damage else 0


def say_damage(a, log):
    for d in log.damage:
        print(f"log: {a.log} is damaged at byte {d.offset}: {d.what}", file=sys.stderr)


def cmd_plot(a):
    from tandem_tools import runplot
    log, _, damaged = read_rows(a)
    say_damage(a, log)  # plotted without the damaged events
    folder = Path(a.out) if a.out else Path(a.log).resolve().parent
    target = folder / (Path(a.log).stem + ".png")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        png = runplot.plot(a.log, str(target))
    except ValueError as e:
        raise SystemExit(f"log: {e}")
    except OSError as e:
        target.unlink(missing_ok=True)  # no picture rather than a cut one
        raise SystemExit(f"log: cannot write '{target}': {e.strerror}")
    print(f"log: {png}", file=sys.stderr)
    return damaged


def cmd_mcap(a):
    from tandem_tools import mcapout
    log, rows, damaged = read_rows(a)
    out = a.out or str(Path(a.log).with_suffix(".mcap"))
    try:
        counts = mcapout.write(out, rows, lcmfile.units())
    except OSError as e:
        raise SystemExit(f"log: cannot write '{out}': {e.strerror}")
    say_damage(a, log)
    print(f"log: {sum(counts.values())} messages on {len(counts)} channels to {out}", file=sys.stderr)
    return damaged


def selected(a):
    log, rows, damaged = read_rows(a)
    fields = [f.strip() for f in a.fields.split(",")] if a.fields else None
    head, data = table(rows, a.channel, fields, a.t_from, a.t_to)
    say_damage(a, log)
    return head, data, damaged


def cmd_csv(a):
    head, data, damaged = selected(a)
    if a.out:
        try:
            f = open(a.out, "w", newline="")
        except OSError as e:
            raise SystemExit(f"log: cannot write '{a.out}': {e.strerror}")
    else:
        f = io.TextIOWrapper(sys.stdout.buffer, newline="", write_through=True)
    w = csv.writer(f)
    try:
        w.writerow(head)
        w.writerows([[fmt(v) for v in r] for r in data])
        f.flush()
        if a.out:
            f.close()
        else:
            f.detach()  # stdout stays open for what follows (the wrapper would close it when dropped)
    except OSError as e:
        if not a.out:
            raise  # stdout: cli.run says so
        raise SystemExit(f"log: cannot write '{a.out}': {e.strerror}")
    if a.out:
        print(f"log: {len(data)} rows of {a.channel} to {a.out}", file=sys.stderr)
    return damaged


def cmd_show(a):
    if a.limit < 0:
        raise SystemExit(f"log show: --limit takes 0 (all) or more, not {a.limit}")
    head, data, damaged = selected(a)
    shown = data if a.limit == 0 else data[:a.limit]
    widths = [max(len(h), *(len(fmt(r[k])) for r in shown)) if shown else len(h) for k, h in enumerate(head)]
    print("  ".join(h.rjust(wd) for h, wd in zip(head, widths)))
    for r in shown:
        print("  ".join(fmt(v).rjust(wd) for v, wd in zip(r, widths)))
    if len(shown) < len(data):
        print(f"... {len(data) - len(shown)} more rows (--limit 0 shows all, ./tandem log csv writes them)")
    return damaged


def cmd_spy(a):
    if a.log and a.lcm_url:
        raise SystemExit("log spy: LOG decodes a file; --lcm-url is for the live window (spy without a LOG)")
    return spy(a)


def cmd_watch(a):
    from tandem_tools import lcmwatch
    for opt in ("duration", "quiet_exit"):
        if getattr(a, opt) is not None and not getattr(a, opt) > 0:
            raise SystemExit(f"log watch: --{opt.replace('_', '-')} takes a positive number of seconds")
    counts = lcmwatch.watch(a.lcm_url, a.duration, a.quiet_exit, None if a.json == "-" else a.json,
                            stream=cli.text_out(a.json))
    if a.json == "-":
        cli.write_json("-", counts, "log watch")
    return 0


def cmd_params(a):
    """the controller's parameters a run used (ctl.* and model.*): a parameter file in params.csv's columns
    (what --params, calibrate --init and params write take), or the firmware's own "name value" lines"""
    from tandem_tools import lcmlog, paramcsv
    log, rows, damaged = read_rows(a)
    msgs = [m for ev, t, m in rows if ev.channel == "TANDEM_PARAMS" and m is not None]
    if not msgs:
        raise SystemExit(f"log params: '{a.log}' holds no TANDEM_PARAMS")
    schema = {r["name"]: r for r in paramcsv.rows()}
    p = msgs[0]
    if a.format == "csv":
        print("name,unit,default,min,max,description")
    for name, value in zip(p.names, p.values):
        if not name.startswith(("ctl.", "model.")):
            continue
        if a.format == "firmware":
            print(f"{name} {value!r}")
        else:
            r = schema.get(name, {"unit": "", "min": "", "max": ""})
            print(f"{name},{r['unit']},{value!r},{r['min']},{r['max']},as the run's controller had it")
    say_damage(a, log)
    return damaged


def add_parser(sub):
    p = cli.add_parser(sub, "log", __doc__)
    verbs = p.add_subparsers(dest="what", metavar="WHAT", required=True)

    def verb(name, func, help_, log=True):
        v = verbs.add_parser(name, help=help_, description=help_)
        if log:
            v.add_argument("log", metavar="LOG", help="an LCM log")
        v.set_defaults(func=func)
        return v

    def window(v):
        v.add_argument("channel", metavar="CHANNEL", help="a channel of the log (log info lists them)")
        v.add_argument("--fields", help="these fields only (comma-separated)")
        v.add_argument("--from", dest="t_from", type=cli.finite_float, metavar="T", help="from this time [s of the log]")
        v.add_argument("--to", dest="t_to", type=cli.finite_float, metavar="T", help="up to this time [s of the log]")

    v = verb("info", cmd_info, "channels, their types (told by fingerprint), counts, rates, first and last time, "
             "gaps, sizes; the run's parameters and events; damage, with its offset")
    cli.add_json(v, "what the log holds")
    v = verb("show", cmd_show, "a channel's messages as a table")
    window(v)
    v.add_argument("--limit", type=int, default=50, help="at most this many rows (50; 0: all)")
    v = verb("csv", cmd_csv, "a channel's messages as CSV, a header row with the units")
    window(v)
    v.add_argument("-o", "--out", metavar="FILE", help="write here (default: stdout)")
    v = verb("plot", cmd_plot, "the picture of the run: payload and target, tracking error, forces and the "
             "squeeze, pad normal forces against friction's need, currents against the limit, the modes as bands")
    v.add_argument("-o", "--out", metavar="DIR", help="the folder for LOG-name.png (default: the log's)")
    v = verb("mcap", cmd_mcap, "every channel as MCAP (JSON messages, a JSON Schema per type with the units), "
             "which Foxglove and PlotJuggler open")
    v.add_argument("-o", "--out", metavar="FILE", help="the MCAP file (default: LOG with .mcap)")
    v = verb("params", cmd_params, "the controller's parameters a run used (ctl.* and model.*), as a parameter "
             "file (what hil run --params, calibrate --init and params write take)")
    v.add_argument("--format", choices=["csv", "firmware"], default="csv", help="csv: params.csv's columns "
                   "(the default); firmware: 'name value' lines, the file tandem_fw_float --params reads")
    v = verb("spy", cmd_spy, "lcm-spy with the project's types: live (a window; a JDK is installed where none is), "
             "or, given a LOG, every event decoded through lcm-spy's type database, counted per channel "
             "(exit 1 if any did not decode)", log=False)
    v.add_argument("log", nargs="?", metavar="LOG", help="decode this file headless instead of a live window")
    v.add_argument("--lcm-url", metavar="URL", help="listen here (default: LCM's own)")
    v = verb("watch", cmd_watch, "live LCM once a second: per channel the messages and their rate, the latest "
             "values that say where the run is; every event as it comes", log=False)
    v.add_argument("--lcm-url", metavar="URL", help="listen here (default: LCM's own)")
    v.add_argument("--duration", type=float, metavar="S", help="stop after this many seconds")
    v.add_argument("--quiet-exit", type=float, metavar="S", help="stop once nothing has come for this many seconds")
    cli.add_json(v, "{channel: messages heard}, at the end,")
