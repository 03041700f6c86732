#!/usr/bin/env python3
"""./tandem params: a live controller's parameters over CAN (HOST_CMD
PARAM_READ / PARAM_WRITE, tandem.dbc).

  ./tandem params read [FILE] --bus URL     every ctl.* and model.* value, as a parameter file
                                            (params.csv's columns; to FILE, else stdout)
  ./tandem params write FILE --bus URL      write a parameter file's values, each read back

URL: hub:HOST:PORT (a Tandem hub or any socketcand server) or socketcan:IF.
A write checks the whole file against params.csv first (names, ranges) and sends
nothing if any row is wrong; it is refused while the controller follows a plan
(approach, grasp, move, insert, release). Exit: 0 done, 1 the controller refused
a value (named), 2 bad input, 3 no answer.
"""
import argparse
import sys
import time
from decimal import Decimal, InvalidOperation
from pathlib import Path

import cantools

sys.path.insert(0, str(Path(__file__).resolve().parent))
from can_tool import open_bus  # noqa: E402
from tandem_tools import paramcsv  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DBC = cantools.database.load_file(str(ROOT / "firmware" / "proto" / "tandem.dbc"))
CMD, REPLY, HB = (DBC.get_message_by_name(n) for n in ("HOST_CMD", "HOST_REPLY", "HB_CTRL"))
MOVING = {"APPROACH", "GRASP", "MOVE", "INSERT", "RELEASE"}
NOT_HOST = next(int(k) for k, v in REPLY.get_signal_by_name("status").choices.items() if str(v) == "NOT_HOST")


def schema():
    """params.csv's controller rows in the firmware table's order: {name: (index, row)}."""
    out = {}
    for row in paramcsv.rows():
        if row["name"].startswith(("ctl.", "model.")):
            out[row["name"]] = (len(out), row)
    return out


def decimal_parts(text):
    """value text -> (mantissa, exp10) as the wire carries it"""
    d = Decimal(text).normalize()
    sign, digits, exp = d.as_tuple()
    m = int("".join(map(str, digits)) or "0") * (-1 if sign else 1)
    while abs(m) > 2**31 - 1:
        m, exp = int(m / 10), exp + 1
    return m, exp


def default_host_node():
    """params.csv's ctl.host_node: the node id a controller obeys HOST_CMDs from"""
    return int(paramcsv.defaults()["ctl.host_node"])


class Controller:
    def __init__(self, url, timeout=3.0, host_node=None):  # a loaded host reads a 1 kHz bus behind
        self.bus, self.seq, self.timeout = open_bus(url), 0, timeout
        self.host = default_host_node() if host_node is None else host_node

    def mode(self, wait_s=3.0):
        t0 = time.monotonic()
        while time.monotonic() - t0 < wait_s:  # a heartbeat every 100 ms; a loaded host reads slowly
            m = self.bus.recv(0.2)
            if m is not None and m.arbitration_id == HB.frame_id:
                return str(HB.decode(m.data)["state"])
        return None

    def request(self, opcode, index, mantissa=0, exp10=0):
        self.seq = (self.seq + 1) & 0xF
        import can
        data = CMD.encode({"opcode": opcode, "seq": self.seq, "index": index, "exp10": exp10, "mantissa": mantissa,
                           "host": self.host})
        self.bus.send(can.Message(arbitration_id=CMD.frame_id, data=data, is_extended_id=False))
        t0 = time.monotonic()
        while time.monotonic() - t0 < self.timeout:
            m = self.bus.recv(0.1)
            if m is not None and m.arbitration_id == REPLY.frame_id:
                r = REPLY.decode(m.data, decode_choices=False)
                if r["status"] == NOT_HOST and r["mantissa"] != self.host:
                    continue  # the answer to another host's command (it carries that host's id)
                if r["seq"] == self.seq:  # the reply to this request, not a stale one
                    return r
        return None

    def close(self):
        self.bus.shutdown()


def status_name(code):
    return str(REPLY.get_signal_by_name("status").choices.get(code, code))


def opcode(name):
    return next(k for k, v in CMD.get_signal_by_name("opcode").choices.items() if str(v) == name)


def read_file(path, sch):
    """the rows of a parameter file, checked against the schema: [(name, text)]"""
    rows, seen = [], {}
    try:
        lines = Path(path).read_text().splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise SystemExit(f"params: cannot read '{path}' as a parameter file: {e}")
    for n, line in enumerate(lines, 1):
        if not line.strip() or line.startswith("#") or line.startswith("name,"):
            continue
        col = line.split(",")
        where = f"{path}:{n}"
        if len(col) < 3:
            raise SystemExit(f"params: {where}: wants name,unit,value[,min,max,description]")
        name, text = col[0].strip(), col[2].strip()
        if name in seen:
            raise SystemExit(f"params: {where}: '{name}' again (first on line {seen[name]}); nothing was written")
        seen[name] = n
        if name not in sch:
            raise SystemExit(f"params: {where}: '{name}' is not a controller parameter (ctl.*, model.* of params.csv)")
        try:
            v = float(Decimal(text))
        except InvalidOperation:
            raise SystemExit(f"params: {where}: '{name}' needs a number, got '{text}'")
        lo, hi = float(sch[name][1]["min"]), float(sch[name][1]["max"])
        if not lo <= v <= hi:
            raise SystemExit(f"params: {where}: '{name}' = {text} is out of range [{lo:g}, {hi:g}] "
                             f"{sch[name][1]['unit']}; nothing was written")
        rows.append((name, text))
    if not rows:
        raise SystemExit(f"params: '{path}' holds no parameters")
    return rows


def cmd_read(a, sch, ctl, out):
    lines = ["name,unit,default,min,max,description"]
    for name, (idx, row) in sch.items():
        r = ctl.request(opcode("PARAM_READ"), idx)
        if r is None:
            print(f"params: no answer reading {name}", file=sys.stderr)
            return 3
        v = Decimal(r["mantissa"]).scaleb(r["exp10"])
        lines.append(f"{name},{row['unit']},{v.normalize():f},{row['min']},{row['max']},read from the controller")
    try:
        out.write("\n".join(lines) + "\n")
        out.flush()
        if out is not sys.stdout:
            out.close()
    except OSError as e:
        print(f"params: cannot write '{a.file}': {e}", file=sys.stderr)
        return 2
    if a.file:
        print(f"params: {len(sch)} parameters read to {a.file}", file=sys.stderr)
    return 0


def cmd_write(a, sch, ctl):
    rows = read_file(a.file, sch)
    mode = ctl.mode()
    if mode is None:
        print("params: no heartbeat from the controller", file=sys.stderr)
        return 3
    if mode in MOVING:
        print(f"params: the controller is in {mode}: parameters are written while it holds or idles", file=sys.stderr)
        return 1
    written = 0
    for name, text in rows:
        m, e = decimal_parts(text)
        if name == "ctl.host_node":  # who may command comes with the controller's start, never over the bus
            now = ctl.request(opcode("PARAM_READ"), sch[name][0])
            if now is not None and Decimal(now["mantissa"]).scaleb(now["exp10"]) != Decimal(m).scaleb(e):
                print(f"params: {name} = {text} not written: it is set at the controller's start (its parameter "
                      f"file), not over the bus", file=sys.stderr)
            continue
        r = ctl.request(opcode("PARAM_WRITE"), sch[name][0], m, e)
        if r is None:
            print(f"params: no answer writing {name} (is --host-node the controller's ctl.host_node? "
                  f"sent as {ctl.host})", file=sys.stderr)
            return 3
        if status_name(r["status"]) == "NOT_HOST":
            print(f"params: the controller obeys another host node than {ctl.host}: give its ctl.host_node with "
                  "--host-node", file=sys.stderr)
            return 1
        if status_name(r["status"]) != "OK":
            print(f"params: the controller refused {name} = {text}: {status_name(r['status'])}", file=sys.stderr)
            return 1
        back = ctl.request(opcode("PARAM_READ"), sch[name][0])
        if back is None or Decimal(back["mantissa"]).scaleb(back["exp10"]) != Decimal(m).scaleb(e):
            print(f"params: {name} reads back other than written", file=sys.stderr)
            return 1
        written += 1
    print(f"params: {written} parameters written and read back", file=sys.stderr)
    return 0


def main():
    ap = argparse.ArgumentParser(prog="./tandem params", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=["read", "write"])
    ap.add_argument("file", nargs="?")
    ap.add_argument("--bus", required=True, help="hub:HOST:PORT or socketcan:IF")
    ap.add_argument("--host-node", type=int, help="the node id to send as (the controller's ctl.host_node; "
                    "default params.csv's)")
    a = ap.parse_args()
    if a.host_node is not None and not 1 <= a.host_node <= 255:
        ap.error("--host-node takes 1-255")
    if a.what == "write" and not a.file:
        ap.error("write needs a FILE")
    sch = schema()
    out = sys.stdout
    if a.what == "write":
        read_file(a.file, sch)  # bad input is refused before the bus is opened
    elif a.file:
        try:
            out = open(a.file, "w")  # an unwritable file is said before the controller is read
        except OSError as e:
            print(f"params: cannot write '{a.file}': {e}", file=sys.stderr)
            return 2
    try:
        ctl = Controller(a.bus, host_node=a.host_node)
    except ConnectionError as e:
        print(f"params: {e}", file=sys.stderr)
        return 3
    except Exception as e:
        print(f"params: cannot open the bus {a.bus}: {e}", file=sys.stderr)
        return 2
    try:
        return cmd_read(a, sch, ctl, out) if a.what == "read" else cmd_write(a, sch, ctl)
    finally:
        ctl.close()


if __name__ == "__main__":
    from tandem_tools import cli
    cli.run(main)
