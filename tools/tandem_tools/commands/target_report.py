"""The size report of a board build: flash, RAM, stack bound.

The size report of a board build (./tandem build --target BOARD prints it):
flash, RAM and a stack bound of every image the build makes.

The stack bound comes from GCC's call graph (-fcallgraph-info=su): the
deepest chain of frames from main, plus the deepest of the interrupt
handlers' chains on top, plus the stacked exception frames. Exit 1 where a
stack bound does not fit the RAM left.
"""
from tandem_tools import cli, exits, image


def run(a):
    imgs = image.images(a.build, a.board)
    if not imgs[0][0].exists():
        raise SystemExit(f"target-report: no {imgs[0][0].name} in '{a.build}' (./tandem build --target {a.board})")
    cli.writable(a.json, "--json")
    reps = [image.report(a.build, a.board, elf, ld) for elf, ld in imgs]
    if a.json:
        cli.write_json(a.json, reps, "target-report")
    ok = all([image.show(r, cli.text_out(a.json)) for r in reps])
    return exits.OK if ok else exits.FAILED


def add_parser(sub):
    p = cli.add_parser(sub, "target-report", __doc__)
    p.add_argument("build", metavar="BUILD_DIR", help="the board build's folder (build-BOARD-NUMERIC)")
    p.add_argument("board", metavar="BOARD", choices=["g474", "m0plus", "an386"])
    cli.add_json(p, "the reports")
    p.set_defaults(func=run)
