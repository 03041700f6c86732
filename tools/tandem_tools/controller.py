"""A live controller's host interface over CAN (HOST_CMD / HOST_REPLY /
HB_CTRL of the DBC): its mode, and requests answered by sequence number, as
the verbs that talk to a controller (params, flash) share it."""
import time
from decimal import Decimal, InvalidOperation
from pathlib import Path

from tandem_tools import bus, canlog, paramcsv

DB = canlog.dbc()
CMD, REPLY, HB = (DB.get_message_by_name(n) for n in ("HOST_CMD", "HOST_REPLY", "HB_CTRL"))
# the modes in which the axes follow a plan, so that parameters wait: the firmware's mode table
# (firmware/core/ctl_mode.c, follows_plan), by the DBC's names; the tool asks first to say why up front,
# the controller refuses the write in those modes whatever a tool asks
MOVING = {"APPROACH", "GRASP", "MOVE", "INSERT", "RELEASE"}
NOT_HOST = next(int(k) for k, v in REPLY.get_signal_by_name("status").choices.items() if str(v) == "NOT_HOST")
# a controller that runs sends HB_CTRL at the DBC's cycle time: five periods without one mean none runs
HB_WAIT_S = 5 * HB.cycle_time / 1000.0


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


def value(reply):
    """a reply's value as the wire gave it (exact)"""
    return Decimal(reply["mantissa"]).scaleb(reply["exp10"])


def default_host_node():
    """params.csv's ctl.host_node: the node id a controller obeys HOST_CMDs from"""
    return int(paramcsv.defaults()["ctl.host_node"])


def add_host_node(parser, what="requests"):
    parser.add_argument("--host-node", type=int, metavar="N", help=f"the node id to send {what} as (the "
                        "controller's ctl.host_node, 1-255; default params.csv's)")


def check_host_node(n):
    if n is not None and not 1 <= n <= 255:
        raise SystemExit(f"--host-node takes 1-255, not {n}")


def answers(reply, opcode_, index, mantissa, exp10):
    """a reply (with the request's sequence number) answers this request: its opcode, and for a parameter
    its index, and for a write the value written, echoed"""
    if reply["opcode"] != opcode_:
        return False
    if opcode_ in (opcode("PARAM_READ"), opcode("PARAM_WRITE")) and reply["index"] != index:
        return False
    if opcode_ == opcode("PARAM_WRITE") and reply["status"] == 0 and \
            Decimal(reply["mantissa"]).scaleb(reply["exp10"]) != Decimal(mantissa).scaleb(exp10):
        return False
    return True


def status_name(code):
    return str(REPLY.get_signal_by_name("status").choices.get(code, code))


def opcode(name):
    return next(k for k, v in CMD.get_signal_by_name("opcode").choices.items() if str(v) == name)


class Controller:
    def __init__(self, url, timeout=3.0, host_node=None):  # a loaded host reads a 1 kHz bus behind
        self.bus, self.seq, self.timeout = bus.open_bus(url), 0, timeout
        self.host = default_host_node() if host_node is None else host_node
        self.others = 0  # replies with this tool's sequence number that answered another host's command

    def mode(self, wait_s=3.0):
        t0 = time.monotonic()
        while time.monotonic() - t0 < wait_s:  # a heartbeat every 100 ms; a loaded host reads slowly
            m = self.bus.recv(0.2)
            if m is not None and m.arbitration_id == HB.frame_id:
                return str(HB.decode(m.data)["state"])
        return None

    def request(self, opcode, index, mantissa=0, exp10=0):
        import can
        self.seq = (self.seq + 1) & 0xF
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
                if r["seq"] != self.seq:
                    continue  # a stale one, or another host's
                if answers(r, opcode, index, mantissa, exp10):
                    return r
                self.others += 1  # the same sequence number, another request: someone else's (not taken)
        return None

    def read(self, index):
        """a parameter's value by its firmware index, or None where no answer came"""
        r = self.request(opcode("PARAM_READ"), index)
        return None if r is None else value(r)

    def close(self):
        self.bus.shutdown()


def read_file(path, sch, who="params"):
    """the rows of a parameter file, checked against the schema: [(name, text)]"""
    rows, seen = [], {}
    try:
        lines = Path(path).read_text().splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise SystemExit(f"{who}: cannot read '{path}' as a parameter file: {e}")
    for n, line in enumerate(lines, 1):
        if not line.strip() or line.startswith("#") or line.startswith("name,"):
            continue
        col = line.split(",")
        where = f"{path}:{n}"
        if len(col) < 3:
            raise SystemExit(f"{who}: {where}: wants name,unit,value[,min,max,description]")
        name, text = col[0].strip(), col[2].strip()
        if name in seen:
            raise SystemExit(f"{who}: {where}: '{name}' again (first on line {seen[name]}); nothing was written")
        seen[name] = n
        if name not in sch:
            raise SystemExit(f"{who}: {where}: '{name}' is not a controller parameter (ctl.*, model.* of params.csv)")
        try:
            v = float(Decimal(text))
        except InvalidOperation:
            raise SystemExit(f"{who}: {where}: '{name}' needs a number, got '{text}'")
        lo, hi = float(sch[name][1]["min"]), float(sch[name][1]["max"])
        if not lo <= v <= hi:
            raise SystemExit(f"{who}: {where}: '{name}' = {text} is out of range [{lo:g}, {hi:g}] "
                             f"{sch[name][1]['unit']}; nothing was written")
        rows.append((name, text))
    if not rows:
        raise SystemExit(f"{who}: '{path}' holds no parameters")
    return rows
