"""The bus key: make one, say where it is, provision a board with it over UDS.

Host commands, replies and heartbeats carry a MAC made with the bus key
(docs/protocol.md "Authenticated host traffic"); without it a tool can read
the bus but not command. The key file is --key FILE, else $TANDEM_KEY, else
~/.config/tandem/bus.key (32 hex digits, mode 600; the HIL makes one on first
use). A board holds its key in its bootloader's slot (docs/bootloader.md "The
bus key"):

  key new                         a new random key at the key file's place
  key path                        where the tools look for it
  key provision --bus URL         the controller hands over to its bootloader
                                  (it must be IDLE), the key is written, the
                                  board resets into the application with it

An empty slot takes the key as it is (provision on a bus you trust: the key
travels in clear); a slot that holds one takes a new key only after
SecurityAccess with the old one (--old-key), and the new key travels wrapped
with the old.
"""
import sys

from tandem_tools import bus as canbus
from tandem_tools import cli, exits
from tandem_tools import key as buskey

UDS_REQUEST, UDS_RESPONSE = 0x7E0, 0x7E8  # tandem.dbc


def provision(a):
    from tandem_tools.uds_flash import Lost, Refused, Session
    key = buskey.load(a.key, "key")
    if key is None:
        raise SystemExit(f"key: no bus key at {buskey.path(a.key)} (key new makes one)")
    old = buskey.load(a.old_key, "key") if a.old_key else None
    if a.timeout <= 0:
        raise SystemExit(f"key: --timeout must be positive, not {a.timeout:g}")
    try:
        bus = canbus.open_bus(a.bus)
    except ConnectionError as e:
        print(f"key: {e}", file=sys.stderr)
        return exits.BROKE
    s = Session(bus, UDS_REQUEST, UDS_RESPONSE, a.timeout)
    try:
        who = s.who()
        if who is None:
            print("key: nothing answers on UDS (no controller, no bootloader)", file=sys.stderr)
            return exits.BROKE
        s.programming_session()
        what = s.provision_key(key, old)
        s.reset()
        print(f"key: the board's key is {'written' if what == 'new' else 'replaced'} "
              f"({buskey.path(a.key)}); it resets into the application with it", file=sys.stderr)
        return exits.OK
    except Refused as e:
        print(f"key: refused: {e}", file=sys.stderr)
        return exits.REFUSED if "session" in str(e) else exits.FAILED
    except Lost as e:
        print(f"key: {e}", file=sys.stderr)
        return exits.BROKE
    finally:
        s.close()
        bus.shutdown()


def run(a):
    if a.what == "new":
        print(buskey.create(a.key))
        return exits.OK
    if a.what == "path":
        p = buskey.path(a.key)
        print(p if p.exists() else f"{p} (none there yet)")
        return exits.OK
    return provision(a)


def add_parser(sub):
    p = cli.add_parser(sub, "key", __doc__)
    verbs = p.add_subparsers(dest="what", metavar="WHAT", required=True)
    n = verbs.add_parser("new", help="a new random key at the key file's place (never over an existing one)")
    w = verbs.add_parser("path", help="where the tools look for the key")
    v = verbs.add_parser("provision", help="write the key into a board's bootloader slot over UDS")
    canbus.add_bus(v)
    v.add_argument("--old-key", metavar="FILE", help="the key the board holds now (to replace it)")
    v.add_argument("--timeout", type=float, default=2.0, help="seconds to wait for each answer (2)")
    for x in (n, w, v):
        x.add_argument("--key", metavar="FILE", help="the key file (default $TANDEM_KEY, else "
                       "~/.config/tandem/bus.key)")
        x.set_defaults(func=run)
