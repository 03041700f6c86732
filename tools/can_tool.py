#!/usr/bin/env python3
"""Tandem on the CAN bus, with the DBC (firmware/proto/tandem.dbc).

  can_tool.py decode FILE [--csv]          decode a capture (candump -l .log, python-can .log/.asc/.blf)
  can_tool.py monitor --bus URL [--seconds S]  decoded live signals (hub:HOST:PORT or socketcan:IF)
  can_tool.py replay CAPTURE --params-log RUN.lcm [--numeric float|fixed]
                                           feed a capture's plant-side frames to the controller
                                           and compare its command frames with the capture's
"""
import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import can
import cantools

ROOT = Path(__file__).resolve().parents[1]
BUILD = Path(os.environ.get("TANDEM_BUILD", ROOT / "build"))
DBC = ROOT / "firmware" / "proto" / "tandem.dbc"


def open_bus(url):
    """python-can's bus for a URL; SystemExit on a malformed one, ConnectionError
    (one line) where nothing answers, before python-can retries for 10 s"""
    if url.startswith("hub:"):
        host, _, port = url[4:].rpartition(":")
        if not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise SystemExit(f"can: bad bus '{url}': expected hub:HOST:PORT (a port 1-65535)")
        import socket
        try:
            socket.create_connection((host, int(port)), timeout=2.0).close()
        except OSError as e:
            raise ConnectionError(f"nothing answers at {host}:{port} ({e.strerror or e}): is a hub running?")
        import logging
        # python-can's socketcand client warns of every element split across two reads: the stream's business
        logging.getLogger("can.interfaces.socketcand").setLevel(logging.ERROR)
        return can.Bus(interface="socketcand", host=host, port=int(port), channel="can0")
    if url.startswith("socketcan:"):
        return can.Bus(interface="socketcan", channel=url.split(":", 1)[1])
    raise SystemExit(f"can: unknown bus '{url}' (hub:HOST:PORT or socketcan:IF)")


def decoded(db, msg):
    try:
        m = db.get_message_by_frame_id(msg.arbitration_id)
    except KeyError:
        return None, None
    try:
        return m.name, m.decode(msg.data, decode_choices=False)
    except Exception:  # wrong length etc.: shown raw
        return m.name, None


def lcm_frames(path):
    """a Tandem LCM log's TANDEM_CAN channel as python-can messages, and the log's damage"""
    from tandem_tools import lcmfile, lcmlog
    log = lcmfile.read(path)
    frame_t = lcmlog.decoders()["TANDEM_CAN"]
    out = []
    for ev in log.events:
        if ev.channel == "TANDEM_CAN" and ev.data[:8] == frame_t._get_packed_fingerprint():
            f = frame_t.decode(ev.data)
            if 0 <= f.dlc <= 8:
                out.append(can.Message(timestamp=f.utime * 1e-6, arbitration_id=f.id, data=bytes(f.data[:f.dlc]),
                                       is_extended_id=False))
    return out, [f"at byte {d.offset}: {d.what}" for d in log.damage]


def frames_of(path, who="can decode"):
    """(messages, problems): a Tandem LCM log, or any capture python-can reads; what could be read, and where it
    stopped being readable. Bad input is a SystemExit naming `who`."""
    p = Path(path)
    if p.is_dir():
        raise SystemExit(f"{who}: '{path}' is a folder, not a capture")
    if not p.exists():
        raise SystemExit(f"{who}: no file '{path}'")
    if p.stat().st_size == 0:
        raise SystemExit(f"{who}: '{path}' is empty")
    with open(p, "rb") as f:
        head = f.read(4)
    if head == bytes.fromhex("EDA1DA01"):
        try:
            return lcm_frames(p)
        except ValueError as e:
            raise SystemExit(f"{who}: {e}")
    try:
        reader = can.LogReader(str(p))
    except ValueError as e:  # an extension python-can has no reader for
        raise SystemExit(f"{who}: {e} (a Tandem LCM log, or a capture: .log (candump -l), .asc, .blf, .csv)")
    except Exception as e:  # a reader that fails on the file's first bytes (an empty .blf, ...)
        raise SystemExit(f"{who}: '{path}' cannot be read as its extension says: {type(e).__name__}: {e}")
    out, problems = [], []
    try:
        for msg in reader:
            out.append(msg)
    except Exception as e:  # a line cut by Ctrl-C, bytes that are not text, a damaged binary capture
        problems.append(f"after frame {len(out)}: {type(e).__name__}: {e}")
    return out, problems


def labelled(db, msg):
    """(message name, [(signal, number, value name or "", unit)]) with the DBC's value tables, or (name, None)"""
    name, sig = decoded(db, msg)
    if not sig:
        return name, None
    m = db.get_message_by_frame_id(msg.arbitration_id)
    out = []
    for k, v in sig.items():
        s = m.get_signal_by_name(k)
        label = str(s.choices[v]) if s.choices and v in s.choices else ""
        out.append((k, v, label, s.unit or ""))
    return name, out


def cmd_decode(a):
    db = cantools.database.load_file(str(DBC))
    msgs, problems = frames_of(a.file)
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
    db = cantools.database.load_file(str(DBC))
    try:
        bus = open_bus(a.bus)
    except (ConnectionError, OSError) as e:
        raise SystemExit(f"can monitor: cannot open {a.bus}: {e}")
    latest, counts = {}, {}
    t_end = time.monotonic() + a.seconds if a.seconds else None
    last = 0
    try:
        while t_end is None or time.monotonic() < t_end:
            msg = bus.recv(timeout=0.1)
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
        bus.shutdown()


def cmd_replay(a):
    cmd = [str(BUILD / "hil" / "tandem_hil"), "replay", a.params_log, "--candump", a.capture, "--numeric", a.numeric]
    return subprocess.call(cmd)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="what", required=True)
    d = sub.add_parser("decode")
    d.add_argument("file")
    d.add_argument("--csv", action="store_true")
    m = sub.add_parser("monitor")
    m.add_argument("--bus", required=True)
    m.add_argument("--seconds", type=float, default=0)
    r = sub.add_parser("replay")
    r.add_argument("capture")
    r.add_argument("--params-log", required=True)
    r.add_argument("--numeric", default="float")
    a = ap.parse_args()
    return {"decode": cmd_decode, "monitor": cmd_monitor, "replay": cmd_replay}[a.what](a) or 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from tandem_tools import cli
    cli.run(main)
