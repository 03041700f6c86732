"""CAN with the DBC: decode a capture, watch a bus, replay into the controller.

Tandem on the CAN bus, with the DBC (firmware/proto/tandem.dbc): decode a
capture, watch a live bus, replay a capture into the controller.

  can decode FILE [--csv]            a capture (candump -l .log, python-can .log/.asc/.blf, a Tandem LCM log)
  can monitor --bus URL [--duration S]  decoded live signals, once a second
  can replay CAPTURE --params-log RUN.lcm [--numeric float|fixed]
                                     feed a capture's plant-side frames to the controller and compare its
                                     command frames with the capture's
"""
import subprocess
import sys
import time

from tandem_tools import bus, cli, paths
from tandem_tools.canlog import dbc, frames_of, labelled


def cmd_decode(a):
    db = dbc()
    msgs, problems = frames_of(a.file)
    if not msgs:
        raise SystemExit(f"can decode: '{a.file}' stops being readable {problems[0]}: no frame could be read"
                         if problems else f"can decode: no frame could be read from '{a.file}'")
    w = None
    if a.csv:
        import csv
        w = csv.writer(sys.stdout)
        w.writerow(["t [s]", "id", "message", "signal", "value", "name", "unit"])
    for msg in msgs:
        name, sig = labelled(db, msg)
        if w:
            for k, v, label, unit in sig or []:
                w.writerow([f"{msg.timestamp:.6f}", f"0x{msg.arbitration_id:03X}", name, k, f"{v:g}", label, unit])
        else:
            body = " ".join(f"{k}={label or format(v, 'g')}" for k, v, label, _ in sig) if sig else msg.data.hex()
            print(f"{msg.timestamp:17.6f} {msg.arbitration_id:03X} {name or '?':<11} {body}")
    print(f"# {len(msgs)} frames", file=sys.stderr)
    for pr in problems:
        print(f"can decode: '{a.file}' stops being readable {pr}", file=sys.stderr)
    return 2 if problems else 0


def cmd_monitor(a):
    if a.duration < 0:
        raise SystemExit(f"can monitor: --duration takes 0 (until Ctrl-C) or more, not {a.duration:g}")
    db = dbc()
    try:
        b = bus.open_bus(a.bus)
    except (ConnectionError, OSError) as e:  # nothing answers there: broke (3), in one line
        raise ConnectionError(f"can monitor: cannot open {a.bus}: {e}")
    latest, counts = {}, {}
    t_end = time.monotonic() + a.duration if a.duration else None
    last = 0
    try:
        while t_end is None or time.monotonic() < t_end:
            msg = b.recv(timeout=0.1)
            if msg is not None:
                name, sig = labelled(db, msg)
                if name:
                    latest[name] = sig
                    counts[name] = counts.get(name, 0) + 1
            if time.monotonic() - last > 1.0:
                last = time.monotonic()
                for name in sorted(latest):
                    sig = latest[name] or []
                    print(f"{name:<11} {counts[name]:>7}  " +
                          " ".join(f"{k}={label or format(v, 'g')}" for k, v, label, _ in sig))
                print("--", flush=True)
    except KeyboardInterrupt:
        pass
    finally:
        b.shutdown()
    return 0


def cmd_replay(a):
    from pathlib import Path
    for what, p in (("the capture", a.capture), ("--params-log", a.params_log)):
        if not Path(p).is_file():
            raise SystemExit(f"can replay: {what} '{p}' is not a file")
    with open(a.capture, "rb") as f:
        if f.read(4) == bytes.fromhex("EDA1DA01"):
            raise SystemExit(f"can replay: '{a.capture}' is an LCM log; the replay takes a candump -l capture "
                             "(tandem_hil replay takes a log's own inputs)")
    cmd = [str(paths.HIL), "replay", a.params_log, "--candump", a.capture, "--numeric", a.numeric]
    return subprocess.call(cmd)


def add_parser(sub):
    p = cli.add_parser(sub, "can", __doc__)
    verbs = p.add_subparsers(dest="what", metavar="WHAT", required=True)
    d = verbs.add_parser("decode", help="decode a capture with the DBC's value tables")
    d.add_argument("file", help="candump -l .log, python-can .log/.asc/.blf/.csv, or a Tandem LCM log")
    d.add_argument("--csv", action="store_true", help="one row per signal, as CSV")
    d.set_defaults(func=cmd_decode)
    m = verbs.add_parser("monitor", help="the latest decoded signals of a live bus, once a second")
    bus.add_bus(m)
    m.add_argument("--duration", "--seconds", dest="duration", type=float, default=0, metavar="S",
                   help="stop after this many seconds (default: at Ctrl-C), as can2lcm and log watch")
    m.set_defaults(func=cmd_monitor)
    r = verbs.add_parser("replay", help="feed a capture's plant-side frames to the controller, compare its commands")
    r.add_argument("capture", help="a candump -l capture of a run")
    r.add_argument("--params-log", required=True, help="the run's LCM log, for its parameters")
    r.add_argument("--numeric", choices=["float", "fixed"], default="float", help="the controller build (float)")
    r.set_defaults(func=cmd_replay)
