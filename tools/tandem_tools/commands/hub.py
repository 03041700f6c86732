"""A standalone loopback CAN hub (the socketcand protocol).

A standalone loopback CAN hub (the socketcand protocol: python-can's
interface=socketcand, channel=can0), for a controller, a HIL run with
--bus hub:HOST:PORT and the tools to meet on.

Bound to another address than loopback (127.0.0.0/8) it needs --token T,
and a client opens the bus by that name (channel=T): anyone who can reach
the port could otherwise command the controller and the drives.
"""

from tandem_tools import cli, paths


def run(a):
    if not 0 <= a.port < 65536:
        raise SystemExit(f"hub: --port takes 0 (any free one) to 65535, not {a.port}")
    cmd = [str(paths.HUB), "--host", a.host, "--port", str(a.port)] + (["--token", a.token] if a.token else [])
    cli.exec_program(cmd)


def add_parser(sub):
    p = cli.add_parser(sub, "hub", __doc__)
    p.add_argument("--host", default="127.0.0.1", help="the address to listen on (127.0.0.1)")
    p.add_argument("--port", type=int, default=29536, help="the port (29536; 0: any free one, said at start)")
    p.add_argument("--token", metavar="T", help="the bus's name a client must open (needed off loopback)")
    p.set_defaults(func=run)
