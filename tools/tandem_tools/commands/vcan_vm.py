"""Run a command in a throwaway qemu guest with vcan0 up.

Run a command inside a throwaway qemu guest with vcan0 up: SocketCAN where
this machine's kernel has none.

  vcan-vm -- build/hil/tandem_hil run hil/scenarios/transport.scn --bus socketcan:vcan0

The guest boots Debian's kernel (fetched once into build/vm) with this
machine's root shared read-only (9p) and the --work folder (default: the
current one) shared back writable at the same path. It prints the command's
output and exits with its status (3 where the guest could not run it).
"""
from tandem_tools import cli, exits, vm


def run(a):
    cmd = a.cmd[1:] if a.cmd[:1] == ["--"] else a.cmd
    if not cmd:
        raise SystemExit("vcan-vm: no command given (vcan-vm -- COMMAND ...)")
    if a.timeout <= 0:
        raise SystemExit(f"vcan-vm: --timeout must be positive, not {a.timeout:g}")
    try:
        return vm.run(cmd, a.work, a.timeout, a.quiet)
    except vm.VmError as e:
        vm.say(str(e))
        return exits.BROKE


def add_parser(sub):
    import argparse
    p = cli.add_parser(sub, "vcan-vm", __doc__)
    p.add_argument("--timeout", type=float, default=900, help="seconds the guest may go without progress (a file "
                   "written in --work, its output) before it is killed; at most 3 times that in all (default 900)")
    p.add_argument("--work", default=".", metavar="DIR", help="folder shared back writable (default: the current one)")
    p.add_argument("--quiet", action="store_true", help="no boot and finish lines")
    p.add_argument("cmd", nargs=argparse.REMAINDER, metavar="-- COMMAND...")
    p.set_defaults(func=run)
