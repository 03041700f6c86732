"""A live controller's parameters over CAN: read them, write a file.

A live controller's parameters over CAN (HOST_CMD PARAM_READ /
PARAM_WRITE, tandem.dbc): read them all as a parameter file, or write one.

  params read [FILE] --bus URL     every ctl.* and model.* value, as a parameter file
                                   (params.csv's columns; to FILE, else stdout)
  params write FILE --bus URL      write a parameter file's values, each read back

A write checks the whole file against params.csv first (names, ranges) and
sends nothing if any row is wrong; it is refused while the controller follows
a plan (approach, grasp, move, insert, release). Exit: 0 done, 1 the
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
    written = 0
    for name, text in rows:
        m, e = ctlbus.decimal_parts(text)
        want = Decimal(m).scaleb(e)
        if name == "ctl.host_node":  # who may command comes with the controller's start, never over the bus
            now = ctl.read(sch[name][0])
            if now is not None and now != want:
                print(f"params: {name} = {text} not written: it is set at the controller's start (its parameter "
                      f"file), not over the bus", file=sys.stderr)
            continue
        r = ctl.request(ctlbus.opcode("PARAM_WRITE"), sch[name][0], m, e)
        if r is None:
            print(f"params: no answer writing {name} (is --host-node the controller's ctl.host_node? "
                  f"sent as {ctl.host})", file=sys.stderr)
            return exits.BROKE
        if ctlbus.status_name(r["status"]) == "NOT_HOST":
            print(f"params: the controller obeys another host node than {ctl.host}: give its ctl.host_node with "
                  "--host-node", file=sys.stderr)
            return exits.FAILED
        if ctl.why(r):
            print(f"params: {ctl.why(r)}; nothing was written", file=sys.stderr)
            return exits.FAILED
        if ctlbus.status_name(r["status"]) != "OK":
            print(f"params: the controller refused {name} = {text}: {ctlbus.status_name(r['status'])}",
                  file=sys.stderr)
            return exits.FAILED
        if ctl.read(sch[name][0]) != want:
            print(f"params: {name} reads back other than written", file=sys.stderr)
            return exits.FAILED
        written += 1
    print(f"params: {written} parameters written and read back", file=sys.stderr)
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
