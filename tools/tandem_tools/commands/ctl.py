"""One host command to a live controller, through its pre-flight: the reply and the mode it ends in.

One host command to a live controller on a bench (HOST_CMD with its MAC,
tandem.dbc), through the controller's own pre-flight: the reply, and then the
mode it ends in, from its authenticated heartbeat.

  ctl --bus URL status            mode, fault, build and parameter schema (UDS 22 F181, F1A1)
  ctl --bus URL grasp             close on the payload and squeeze (ctl.f_in): ends in HOLD
  ctl --bus URL move D            carry the payload D metres (ctl.move_duration, ctl.move_transition)
  ctl --bus URL insert D          move D metres against the fixture wall
  ctl --bus URL step D            step the payload's target by D metres
  ctl --bus URL squeeze F         a new squeeze force F (N): ctl.f_in, checked against the grip held
  ctl --bus URL release           open the pads (from HOLD, and from SAFE_HOLD after a fault)
  ctl --bus URL idle              back to IDLE (clears a fault)

The controller steps on its SYNC: a bench needs its SYNC master running (a
rig's, or `tandem_hil plant`). A refusal prints the controller's reason (the
limit, the shortfall, when along the plan). Exit: 0 taken, and the mode
reached printed; 1 taken, but the controller ended in FAULT or SAFE_HOLD (a
release still backing off when --wait ran out, too); 2 bad input; 3 no
answer; 4 refused (WRONG_STATE or a limit), nothing done.
"""
import sys
import time

from tandem_tools import bus, cli, exits, paramcsv
from tandem_tools import controller as ctlbus

# what each verb sends: (opcode, the mode asked for, or the parameter written; whether it takes a number)
VERBS = {"grasp": ("MODE", "GRASP"), "release": ("MODE", "RELEASE"), "idle": ("MODE", "IDLE"),
         "move": ("MOVE", None), "insert": ("INSERT", None), "step": ("STEP", None),
         "squeeze": ("PARAM_WRITE", "ctl.f_in")}
TAKES_VALUE = {"move", "insert", "step", "squeeze"}
UNITS = {"move": "m", "insert": "m", "step": "m", "squeeze": "N"}
# the modes a verb ends in, where not the first outside a plan's: a release from SAFE_HOLD backs off in
# SAFE_HOLD before it is IDLE
ENDS = {"release": {"IDLE", "FAULT"}, "idle": {"IDLE"}}


def state_code(name):
    return next(int(k) for k, v in ctlbus.HB.get_signal_by_name("state").choices.items() if str(v) == name)


def read_did(ctl, did, timeout=1.0):
    """a UDS ReadDataByIdentifier, single frames: the data after the DID, or None (a negative answer, none)"""
    import can
    req = ctlbus.DB.get_message_by_name("UDS_REQUEST").frame_id
    rsp = ctlbus.DB.get_message_by_name("UDS_RESPONSE").frame_id
    for _ in range(3):
        ctl.bus.send(can.Message(arbitration_id=req, is_extended_id=False,
                                 data=bytes([3, 0x22, did >> 8, did & 0xFF, 0xCC, 0xCC, 0xCC, 0xCC])))
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            m = ctl.bus.recv(0.1)
            if m is None or m.arbitration_id != rsp or not m.data or m.data[0] > 7:
                continue
            d = bytes(m.data[1:1 + m.data[0]])
            if d[:1] == b"\x7f" and d[1:2] == b"\x22":
                return None
            if d[:3] == bytes([0x62, did >> 8, did & 0xFF]):
                return d[3:]
    return None


def settle(ctl, wait_s, ends=None):
    """the mode the controller ends in: the first its heartbeat gives in `ends` (default: outside a plan's
    modes) within wait_s, else the last it gave"""
    t0, mode = time.monotonic(), None
    while time.monotonic() - t0 < wait_s:
        m = ctl.mode(wait_s=1.0)
        mode = m or mode
        if m is not None and (m in ends if ends else m not in ctlbus.MOVING):
            return m
    return mode


def status(a, ctl):
    mode = ctl.mode()
    if mode is None:
        print(f"ctl: no heartbeat from a controller on {a.bus} (or none whose MAC checks under the key)",
              file=sys.stderr)
        return exits.BROKE
    build, schema = read_did(ctl, 0xF181), read_did(ctl, 0xF1A1)
    ours = paramcsv.schema_hash()
    line = f"mode {mode}" + (f" ({ctl.fault})" if ctl.fault not in (None, "NONE") else "")
    if build:
        line += f", build {build[:3].decode(errors='replace')} " + ("fixed" if build[3:4] == b"X" else "float")
    if schema and len(schema) == 4:
        theirs = int.from_bytes(schema, "big")
        line += f", parameter schema {theirs:08X}" + ("" if theirs == ours else
                                                      f" (this tree's params.csv: {ours:08X}: another build)")
    print(line)
    return exits.OK


def command(a, ctl):
    op, what = VERBS[a.verb]
    if a.verb in TAKES_VALUE:
        if a.value is None:
            raise SystemExit(f"ctl {a.verb}: give the {'force (N)' if a.verb == 'squeeze' else 'distance (m)'}")
        text = a.value
    elif a.value is not None:
        raise SystemExit(f"ctl {a.verb}: takes no value (got '{a.value}')")
    if op == "MODE":
        index, (m, e) = 0, (state_code(what), 0)
    elif op == "PARAM_WRITE":
        index, (m, e) = ctlbus.schema()[what][0], ctlbus.decimal_parts(text)
    else:
        index, (m, e) = 0, ctlbus.decimal_parts(text)
    said = a.verb + (f" {text} {UNITS[a.verb]}" if a.verb in TAKES_VALUE else "")
    r = ctl.request(ctlbus.opcode(op), index, m, e)
    if r is None:
        print(f"ctl: no answer to {said} from the controller on {a.bus}", file=sys.stderr)
        return exits.BROKE
    if ctl.why(r):
        print(f"ctl: {said} not taken: {ctl.why(r)}", file=sys.stderr)
        return exits.FAILED
    status_ = ctlbus.status_name(r["status"])
    if status_ == "NOT_HOST":
        print(f"ctl: the controller obeys another host node than {ctl.host}: --host-node N", file=sys.stderr)
        return exits.REFUSED
    if status_ != "OK":
        why = status_
        if status_.startswith("REFUSED_"):
            if status_ != "REFUSED_LAW_UNSTABLE":
                why += f", short by {ctlbus.value(r).normalize():f}"
            at = ctl.follow_up(ctlbus.opcode(op), index, m, e)
            if at is not None and ctlbus.status_name(at["status"]) == "REFUSAL_AT":
                why += f", at {ctlbus.value(at).normalize():f} s into the plan"
        elif status_ == "WRONG_STATE":
            why += f" (the controller is in {ctl.mode() or 'a mode its heartbeat does not say'})"
        print(f"ctl: {said} refused: {why}", file=sys.stderr)
        return exits.REFUSED
    mode = settle(ctl, a.wait, ENDS.get(a.verb))
    fault = f" ({ctl.fault})" if ctl.fault not in (None, "NONE") else ""
    print(f"{said}: taken; mode {mode or 'unknown (no heartbeat)'}{fault}")
    if mode is None:
        return exits.BROKE
    return exits.FAILED if mode in ("FAULT", "SAFE_HOLD") else exits.OK


def run(a):
    ctlbus.check_host_node(a.host_node)
    if a.wait <= 0:
        raise SystemExit("ctl: --wait takes a positive number of seconds")
    try:
        ctl = ctlbus.Controller(a.bus, host_node=a.host_node, key=a.key, who="ctl")
    except ConnectionError as e:
        print(f"ctl: {e}", file=sys.stderr)
        return exits.BROKE
    except Exception as e:  # python-can's own errors (no such interface, ...)
        raise SystemExit(f"ctl: cannot open the bus {a.bus}: {e}")
    try:
        return status(a, ctl) if a.verb == "status" else command(a, ctl)
    finally:
        ctl.close()


def add_parser(sub):
    p = cli.add_parser(sub, "ctl", __doc__)
    bus.add_bus(p)
    ctlbus.add_host_node(p)
    p.add_argument("--wait", type=float, default=15.0, metavar="S",
                   help="how long to wait for the mode a command ends in (default 15 s)")
    p.add_argument("verb", choices=["status", *VERBS], metavar="VERB",
                   help="status, " + ", ".join(VERBS))
    p.add_argument("value", nargs="?", help="the distance (m) of move, insert, step; the force (N) of squeeze")
    p.set_defaults(func=run)
