"""Create and bring up a vcan interface here (where the kernel has vcan).

It needs root, and a kernel with vcan; where either is missing it says so and
what to do instead (./tandem vcan-vm), exit 4.
"""
from tandem_tools import cli, vm


def run(a):
    return vm.up(a.ifname)


def add_parser(sub):
    p = cli.add_parser(sub, "vcan", __doc__)
    verbs = p.add_subparsers(dest="what", metavar="WHAT", required=True)
    u = verbs.add_parser("up", help="create and bring up a vcan interface here")
    u.add_argument("ifname", nargs="?", default="vcan0", metavar="IF", help="the interface (vcan0)")
    u.set_defaults(func=run)
