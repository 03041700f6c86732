"""A live controller's host interface over CAN (HOST_CMD / HOST_REPLY /
HB_CTRL of the DBC, each with its MAC frame: docs/protocol.md "Authenticated
host traffic"): its mode, and requests bound to their answers, as the verbs
that talk to a controller (params, flash) share it."""
import time
from decimal import Decimal, InvalidOperation
from pathlib import Path

from tandem_tools import bus, canlog, key as buskey, paramcsv

DB = canlog.dbc()
CMD, REPLY, HB = (DB.get_message_by_name(n) for n in ("HOST_CMD", "HOST_REPLY", "HB_CTRL"))
CMD_MAC, REPLY_MAC, HB_MAC = (DB.get_message_by_name(n) for n in ("HOST_CMD_MAC", "HOST_REPLY_MAC", "HB_CTRL_MAC"))
# the modes in which the axes follow a plan, so that parameters wait: the firmware's mode table
# (firmware/core/ctl_mode.c, follows_plan), by the DBC's names; the tool asks first to say why up front,
# the controller refuses the write in those modes whatever a tool asks
MOVING = {"APPROACH", "GRASP", "MOVE", "INSERT", "RELEASE"}
def _status(name):
    return next(int(k) for k, v in REPLY.get_signal_by_name("status").choices.items() if str(v) == name)


NOT_HOST, NOT_AUTHENTICATED, STALE, NO_KEY = (_status(n) for n in ("NOT_HOST", "NOT_AUTHENTICATED", "STALE",
                                                                    "NO_KEY"))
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
    """--host-node and --key: who the requests come from, and the key they are authenticated with"""
    parser.add_argument("--host-node", type=int, metavar="N", help=f"the node id to send {what} as (the "
                        "controller's ctl.host_node, 1-255; default params.csv's)")
    parser.add_argument("--key", metavar="FILE", help="the bus key the controller was given (default $TANDEM_KEY, "
                        "else ~/.config/tandem/bus.key); without it the controller refuses every command")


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
    def __init__(self, url, timeout=3.0, host_node=None, key=None, who="tandem"):  # a loaded host reads slowly
        self.key, self.key_path, self.who = buskey.load(key, who), key, who
        self.bus, self.seq, self.timeout = bus.open_bus(url), 0, timeout
        self.host = default_host_node() if host_node is None else host_node
        self.others = 0  # replies with this tool's sequence number that answered another host's command
        self.forged = 0  # replies and heartbeats whose MAC does not check: not the controller's, not taken
        self.unverified = 0  # ... of them, those that answered this tool's request by sequence and freshness
        # the controller's session and this tool's freshness, learnt on contact; both start where a replayed
        # answer to an earlier tool's first requests cannot match (a random sequence number and freshness)
        import secrets
        self.session, self.fresh = 0, secrets.randbelow(1 << 30)
        self.seq = secrets.randbelow(16)
        self.hb_fresh = 0  # the last heartbeat counter taken: a recorded heartbeat is not taken again
        self.fault = None  # the fault code's name the last heartbeat taken gave

    def _authentic(self, frame, mac_msg, session):
        """whether a MAC frame authenticates frame (a can.Message) under session: (ok, its freshness)"""
        m = REPLY_MAC.decode(mac_msg.data)
        if self.key is None:
            return False, m["fresh"]
        return buskey.frame_mac(self.key, frame.arbitration_id, frame.data, session, m["fresh"]) == m["mac"], \
            m["fresh"]

    def mode(self, wait_s=3.0):
        """the controller's mode from its heartbeat; with a key, only from one whose MAC checks (after a first
        request has learnt the session)"""
        if self.key is not None and not self.session:
            self.request(opcode("PARAM_READ"), 0)
        t0, hb = time.monotonic(), None
        while time.monotonic() - t0 < wait_s:  # a heartbeat every 100 ms; a loaded host reads slowly
            m = self.bus.recv(0.2)
            if m is None:
                continue
            if m.arbitration_id == HB.frame_id:
                hb = m
                if self.key is None:
                    return self._heartbeat(m)
            elif m.arbitration_id == HB_MAC.frame_id and hb is not None:
                ok, fresh = self._authentic(hb, m, self.session)
                if ok and fresh > self.hb_fresh:
                    self.hb_fresh = fresh
                    return self._heartbeat(hb)
                self.forged += 1
        return None

    def _heartbeat(self, frame):
        """a heartbeat taken: its state's name (its fault's in self.fault)"""
        hb = HB.decode(frame.data)
        self.fault = str(hb["fault"])
        return str(hb["state"])

    def follow_up(self, opcode_, index=0, mantissa=0, exp10=0):
        """the next reply to the request last sent (a refusal's REFUSAL_AT), or None"""
        return self._answer(opcode_, index, mantissa, exp10)

    def _send(self, opcode_, index, mantissa, exp10):
        import can
        self.seq = (self.seq + 1) & 0xF
        self.fresh += 1
        data = CMD.encode({"opcode": opcode_, "seq": self.seq, "index": index, "exp10": exp10, "mantissa": mantissa,
                           "host": self.host})
        mac = 0 if self.key is None else buskey.frame_mac(self.key, CMD.frame_id, data, self.session, self.fresh)
        self.bus.send(can.Message(arbitration_id=CMD.frame_id, data=data, is_extended_id=False))
        self.bus.send(can.Message(arbitration_id=CMD_MAC.frame_id, data=CMD_MAC.encode({"fresh": self.fresh,
                                                                                          "mac": mac}),
                                  is_extended_id=False))

    def _answer(self, opcode_, index, mantissa, exp10):
        """the reply to the request just sent: its sequence number, its freshness (and the MAC over both, with a
        key), its opcode and index; None when none came in time"""
        t0, pending = time.monotonic(), []  # the latest replies waiting for their MAC frame
        while time.monotonic() - t0 < self.timeout:
            m = self.bus.recv(0.1)
            if m is None:
                continue
            if m.arbitration_id == REPLY.frame_id:
                r = REPLY.decode(m.data, decode_choices=False)
                if r["status"] == NO_KEY and r["seq"] == self.seq:
                    return r  # a controller without a key cannot make a MAC: said as it is (a forger can only deny)
                pending = (pending + [m])[-4:]
                continue
            if m.arbitration_id != REPLY_MAC.frame_id or not pending:
                continue
            frame, ok, fresh = None, False, None
            for cand in reversed(pending):  # the reply it authenticates, newest first (a forged one between costs
                r = REPLY.decode(cand.data, decode_choices=False)  # nothing)
                # a refusal of authentication carries the controller's session, whose MAC it is made with
                session = r["mantissa"] if r["status"] == NOT_AUTHENTICATED else self.session
                ok, fresh = self._authentic(cand, m, session)
                if ok or self.key is None:
                    frame = cand
                    break
            if frame is None:
                self.forged += 1
                r = REPLY.decode(pending.pop().data, decode_choices=False)
                if r["seq"] == self.seq and REPLY_MAC.decode(m.data)["fresh"] == self.fresh:
                    self.unverified += 1  # an answer to this request, by what it says, that does not check
                continue
            pending.remove(frame)
            r = REPLY.decode(frame.data, decode_choices=False)
            if r["status"] == NOT_HOST and r["mantissa"] != self.host:
                continue  # the answer to another host's command (it carries that host's id)
            if r["seq"] != self.seq or fresh != self.fresh:
                continue  # a stale one, or another host's
            if r["status"] in (NOT_AUTHENTICATED, STALE, NO_KEY) or answers(r, opcode_, index, mantissa, exp10):
                return r
            self.others += 1  # the same sequence number, another request: someone else's (not taken)
        return None

    def request(self, opcode_, index, mantissa=0, exp10=0):
        """send a request and return its reply (None: none came). With a key, a first contact learns the
        controller's session (a NOT_AUTHENTICATED reply carries it) and its last freshness (STALE), each from a
        reply whose MAC checks, and sends again: nothing was done by the refused ones"""
        for _ in range(3):
            self._send(opcode_, index, mantissa, exp10)
            r = self._answer(opcode_, index, mantissa, exp10)
            if r is None or self.key is None:
                return r
            if r["status"] == NOT_AUTHENTICATED and r["mantissa"] != self.session:
                self.session = r["mantissa"]
            elif r["status"] == STALE and r["mantissa"] >= self.fresh:
                self.fresh = r["mantissa"]
            else:
                return r
        return r

    def why(self, r):
        """what a reply that refused to authenticate a request means, in words (None for any other)"""
        where = buskey.path(self.key_path)
        if r["status"] == NOT_AUTHENTICATED:
            return (f"the controller takes commands only with the bus key's MAC, and there is no key at {where}"
                    if self.key is None else f"the bus key {where} is not the controller's")
        if r["status"] == STALE:
            return "the controller took the request's freshness as a replay (another tool with the key is on the bus)"
        if r["status"] == NO_KEY:
            return "the controller has no bus key provisioned, and takes no command (docs/protocol.md)"
        return None

    def read(self, index):
        """a parameter's value by its firmware index, or None where no answer came; SystemExit (one line) where
        the controller refused the request's authentication"""
        r = self.request(opcode("PARAM_READ"), index)
        if r is None and self.unverified:
            raise SystemExit(f"{self.who}: the bus key {buskey.path(self.key_path)} is not the controller's: its "
                             "answers do not check under it (or another node forges them)")
        if r is not None and self.why(r):
            raise SystemExit(f"{self.who}: {self.why(r)}")
        return None if r is None or r["status"] != 0 else value(r)

    def close(self):
        self.bus.shutdown()


MAX_FILE = 4 << 20  # bytes: params.csv is 8 KiB; a file of comments need not be read forever


def read_file(path, sch, who="params"):
    """the rows of a parameter file, checked against the schema: [(name, text)]"""
    rows, seen = [], {}
    try:
        if not Path(path).is_file():
            raise OSError(0, "not a regular file" if Path(path).exists() else "no such file")
        if Path(path).stat().st_size > MAX_FILE:
            raise OSError(0, f"{Path(path).stat().st_size} bytes; a parameter file is at most {MAX_FILE}")
        lines = Path(path).read_text().splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise SystemExit(f"{who}: cannot read '{path}' as a parameter file: {getattr(e, 'strerror', None) or e}")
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
        except (InvalidOperation, ValueError):  # (a signaling NaN does not convert)
            raise SystemExit(f"{who}: {where}: '{name}' needs a number, got '{text}'")
        lo, hi = float(sch[name][1]["min"]), float(sch[name][1]["max"])
        if not lo <= v <= hi:
            raise SystemExit(f"{who}: {where}: '{name}' = {text} is out of range [{lo:g}, {hi:g}] "
                             f"{sch[name][1]['unit']}; nothing was written")
        rows.append((name, text))
    if not rows:
        raise SystemExit(f"{who}: '{path}' holds no parameters")
    return rows
