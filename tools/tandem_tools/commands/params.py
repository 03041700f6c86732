"""A live controller's parameters over CAN: read them, write a file.

A live controller's parameters over CAN (HOST_CMD PARAM_READ /
PARAM_WRITE, tandem.dbc): read them all as a parameter file, or write one.

  params read [FILE] --bus URL     every ctl.* and model.* value, as a parameter file
                                   (params.csv's columns; to FILE, else stdout)
  params write FILE --bus URL      write a parameter file's values, each read back

A write checks the whole file against params.csv first (names, ranges) and
sends nothing if any row is wrong; it is refused while the controller follows
a plan (approach, grasp, move, insert, release). A file is written whole or
not at all: the values it changes are read first, and if the controller
refuses one (or stops answering), those written before it are written back,
each read back, and the tool says so (or names what could not be restored). Exit: 0 done, 1 the
controller refused a value (named), 2 bad input, 3 no answer, 4 refused up
front: the controller follows a plan (nothing written).
"""
import sys

from tandem_tools import bus, cli, exits
from tandem_tools import controller as ctlbus


def others_said(ctl):
    if ctl.others:
        print(f"params: {ctl.others} replies answered another host's requests (another client on the bus as the "
              "host node): not taken", file=sys.stderr)


def cmd_read(a, sch, ctl, out):
    lines = ["name,unit,default,min,max,description"]
    for name, (idx, row) in sch.items():
        v = ctl.read(idx)
        if v is None:
            print(f"params: no answer reading {name}", file=sys.stderr)
            return exits.BROKE
        lines.append(f"{name},{row['unit']},{v.normalize():f},{row['min']},{row['max']},read from the controller")
    try:
        out.write("\n".join(lines) + "\n")
        out.flush()
        if out is not sys.stdout:
            out.close()
    except OSError as e:
        raise SystemExit(f"params: cannot write '{a.file}': {e}")
    if a.file:
        print(f"params: {len(sch)} parameters read to {a.file}", file=sys.stderr)
    others_said(ctl)
    return exits.OK


def cmd_write(a, sch, ctl):
    from decimal import Decimal
    rows = ctlbus.read_file(a.file, sch)
    mode = ctl.mode()
    if mode is None:
        print("params: no heartbeat from the controller", file=sys.stderr)
        return exits.BROKE
    if mode in ctlbus.MOVING:
        print(f"params: the controller is in {mode}: parameters are written while it holds or idles; nothing was "
              "written", file=sys.stderr)
        return exits.REFUSED
    # a file is written whole or not at all: what it changes is read first, and rolled back on a failure
    PARAM_WRITE = ctlbus.opcode("PARAM_WRITE")
    before = {}
    for name, _ in rows:
        v = ctl.read(sch[name][0])
        if v is None:
            print(f"params: no answer reading {name} before writing; nothing was written", file=sys.stderr)
            return exits.BROKE
        before[name] = v
    written = []

    def undo(why, rc):
        """roll back what was written, each read back; say so in one line; rc"""
        lost = []
        for name in reversed(written):
            m, e = ctlbus.decimal_parts(f"{before[name]:f}")
            r = ctl.request(PARAM_WRITE, sch[name][0], m, e)
            if r is None or r["status"] != 0 or ctl.read(sch[name][0]) != before[name]:
                lost.append(name)
        if not written:
            print(f"params: {why}; nothing was written", file=sys.stderr)
        elif not lost:
            print(f"params: {why}; the {len(written)} value(s) written before it were rolled back: nothing changed",
                  file=sys.stderr)
        else:
            print(f"params: {why}; {len(written) - len(lost)} of {len(written)} rolled back, not {', '.join(lost)}: "
                  "the controller holds part of the file", file=sys.stderr)
        return rc

    for name, text in rows:
        m, e = ctlbus.decimal_parts(text)
        want = Decimal(m).scaleb(e)
        if name == "ctl.host_node":  # who may command comes with the controller's start, never over the bus
            if before[name] != want:
                print(f"params: {name} = {text} not written: it is set at the controller's start (its parameter "
                      f"file), not over the bus", file=sys.stderr)
            continue
        if before[name] == want:
            continue  # already so: nothing to write or to roll back
        r = ctl.request(PARAM_WRITE, sch[name][0], m, e)
        if r is None:
            return undo(f"no answer writing {name} (is --host-node the controller's ctl.host_node? sent as "
                        f"{ctl.host})", exits.BROKE)
        if ctlbus.status_name(r["status"]) == "NOT_HOST":
            return undo(f"the controller obeys another host node than {ctl.host}: give its ctl.host_node with "
                        "--host-node", exits.FAILED)
        if ctl.why(r):
            return undo(ctl.why(r), exits.FAILED)
        if ctlbus.status_name(r["status"]) != "OK":
            return undo(f"the controller refused {name} = {text}: {ctlbus.status_name(r['status'])}", exits.FAILED)
        written.append(name)
        if ctl.read(sch[name][0]) != want:
            return undo(f"{name} reads back other than written", exits.FAILED)
    print(f"params: {len(written)} parameters written and read back"
          + (f" ({len(rows) - len(written)} already so)" if len(rows) > len(written) else ""), file=sys.stderr)
    others_said(ctl)
    return exits.OK


def run(a):
    ctlbus.check_host_node(a.host_node)
    sch = ctlbus.schema()
    out = sys.stdout
    if a.what == "write":
        ctlbus.read_file(a.file, sch)  # bad input is refused before the bus is opened
    elif a.file:
        try:
            out = open(a.file, "w")  # an unwritable file is said before the controller is read
        except OSError as e:
            raise SystemExit(f"params: cannot write '{a.file}': {e.strerror}")
    try:
        ctl = ctlbus.Controller(a.bus, host_node=a.host_node, key=a.key, who="params")
    except ConnectionError as e:
        print(f"params: {e}", file=sys.stderr)
        return exits.BROKE
    except Exception as e:  # python-can's own errors (no such interface, ...) are no OSError
        raise SystemExit(f"params: cannot open the bus {a.bus}: {e}")
    try:
        return cmd_read(a, sch, ctl, out) if a.what == "read" else cmd_write(a, sch, ctl)
    finally:
        ctl.close()


def add_parser(sub):
    p = cli.add_parser(sub, "params", __doc__)
    verbs = p.add_subparsers(dest="what", metavar="WHAT", required=True)
    r = verbs.add_parser("read", help="every ctl.* and model.* value of a live controller, as a parameter file")
    r.add_argument("file", nargs="?", help="write it here (default: stdout)")
    w = verbs.add_parser("write", help="write a parameter file's values into a live controller, each read back")
    w.add_argument("file", help="a parameter file (params.csv's columns; a calibration's --out)")
    for v in (r, w):
        bus.add_bus(v)
        ctlbus.add_host_node(v)
        v.set_defaults(func=run)
