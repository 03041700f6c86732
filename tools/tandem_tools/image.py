"""The size report of a target image (./tandem build --target BOARD): flash,
RAM, and a stack bound from GCC's call graph (-fcallgraph-info=su): the
deepest chain of frames from main, plus the deepest of the interrupt
handlers' chains on top (the tick and the CAN interrupt share one priority:
they do not nest on each other), plus the stacked exception frames. An
indirect call (the node's send hook) is counted as the largest frame of any
function it could be. Every image of the build: the node, and on the g474
its bootloader, each against its own linker script.
"""
import re
import subprocess
from pathlib import Path

from tandem_tools import paths
# what runs: the thread (main) and the handlers that can interrupt it (the
# node's tick and CAN interrupt share one priority: one of them at a time)
ROOTS = {"thread": ["main"], "interrupts": ["SysTick_Handler", "FDCAN1_IT0_IRQHandler"]}
# what a handler calls through a pointer the graph cannot follow: the CAN
# interrupt's driver hands each frame to the node's on_frame
THROUGH = {"FDCAN1_IT0_IRQHandler": "on_frame"}


def call_graph(build, elf):
    """frames and calls of one image: the .ci files of its own objects"""
    frames, edges = {}, {}
    for ci in (Path(build) / "CMakeFiles" / f"{Path(elf).stem}.dir").rglob("*.ci"):
        for line in ci.read_text().splitlines():
            m = re.match(r'node: \{ title: "([^"]+)" label: "([^"]*)"', line)
            if m:
                title, label = m.groups()
                size = re.search(r"\\n(\d+) bytes", label)
                if size:
                    frames[title.split(":")[-1]] = int(size.group(1))
            m = re.match(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', line)
            if m:
                edges.setdefault(m.group(1).split(":")[-1], set()).add(m.group(2).split(":")[-1])
    return frames, edges


def deepest(fn, frames, edges, seen=()):
    """bytes of the deepest chain of frames from fn (a recursion counts once)"""
    if fn in seen:
        return 0
    own = frames.get(fn, 0) if fn != "__indirect_call" else max(frames.values(), default=0)
    return own + max((deepest(c, frames, edges, seen + (fn,)) for c in edges.get(fn, ())), default=0)


def memory(build, name):
    """{FLASH: bytes, RAM: bytes} from the image's linker script as the build linked it (the build's own
    NAME.ld, preprocessed from its layout header, else ports/cortexm/NAME.ld): LENGTH a number with K or M,
    or integer arithmetic"""
    made = Path(build) / f"{name}.ld"
    text = (made if made.exists() else paths.ROOT / "firmware" / "ports" / "cortexm" / f"{name}.ld").read_text()
    out = {}
    for m in re.finditer(r"^\s*(\w+)\s*\([rwx]+\)\s*:.*LENGTH\s*=\s*([^\n,]+?)\s*$", text, re.M):
        expr = re.sub(r"\b(\d+)([KM])\b", lambda k: str(int(k.group(1)) * (1024 if k.group(2) == "K" else 1 << 20)),
                      m.group(2))
        if not re.fullmatch(r"[0-9a-fA-Fx+\-*/() ]+", expr):
            raise ValueError(f"{name}.ld: LENGTH {m.group(2)} is not plain arithmetic")
        out[m.group(1)] = int(eval(expr, {"__builtins__": {}}))  # integer arithmetic of a linker script we own
    return out


def images(build, board):
    """(ELF, linker script name) of every image a target build makes: the node, and on the g474 its bootloader"""
    out = [(Path(build) / f"tandem_fw_{board}.elf", board)]
    boot = Path(build) / f"tandem_boot_{board}.elf"
    if boot.exists():
        out.append((boot, f"boot_{board}"))
    return out


def report(build, board, elf=None, ld=None):
    elf = Path(elf) if elf else Path(build) / f"tandem_fw_{board}.elf"
    out = subprocess.run(["arm-none-eabi-size", "-A", str(elf)], capture_output=True, text=True, check=True).stdout
    sec = {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\.\S+)\s+(\d+)", out, re.M)}
    flash = sec.get(".text", 0) + sec.get(".ARM.exidx", 0) + sec.get(".data", 0)
    ram = sec.get(".data", 0) + sec.get(".bss", 0) + sec.get(".noinit", 0)
    frames, edges = call_graph(build, elf)
    thread = max(deepest(r, frames, edges) for r in ROOTS["thread"])
    isr = {r: deepest(r, frames, edges) + (deepest(THROUGH[r], frames, edges) if r in THROUGH else 0)
           for r in ROOTS["interrupts"] if r in frames}
    stack = thread + max(isr.values(), default=0) + 8 * 4 * (1 + (1 if isr else 0))  # + the stacked frames
    mem = memory(build, ld or board)
    return {"board": board, "elf": str(elf), "flash_bytes": flash, "flash_total": mem["FLASH"], "ram_bytes": ram,
            "ram_total": mem["RAM"], "stack_bound_bytes": stack, "stack_thread_bytes": thread, "stack_isr_bytes": isr,
            "ram_left_for_stack": mem["RAM"] - ram}


def show(r, out):
    """the report as lines; False where the stack bound does not fit the RAM left"""
    print(f"{r['elf']}", file=out)
    print(f"  flash  {r['flash_bytes']:7d} of {r['flash_total']} bytes "
          f"({100 * r['flash_bytes'] / r['flash_total']:.1f} %)", file=out)
    print(f"  RAM    {r['ram_bytes']:7d} of {r['ram_total']} bytes (.data, .bss, .noinit; "
          f"{r['ram_left_for_stack']} left)", file=out)
    isr = " or ".join(f"{k} {v}" for k, v in r["stack_isr_bytes"].items()) or "nothing"
    print(f"  stack  {r['stack_bound_bytes']:7d} bytes at most (main {r['stack_thread_bytes']}, nested on it: {isr}; "
          f"from -fcallgraph-info)", file=out)
    return r["stack_bound_bytes"] < r["ram_left_for_stack"]
