"""The core on an emulated Cortex-M4 on a run's inputs, against the host.

The controller core on an emulated Cortex-M4 (QEMU's mps2-an386), on the
inputs a HIL run recorded, against the host build of the same numeric type.

The run's controller inputs (its TANDEM_CAN frames to the controller and its
TANDEM_PARAMS) become one stream (`tandem_hil replay LOG --export`); the same
replay loop (firmware/app/fw_replay.c) runs it on the host build and in the
an386 image under `qemu-system-arm -icount shift=0`. The fixed-point outputs
must be identical byte for byte, every frame of every cycle; the float build
on the FPU must give the host float build's drive currents within P % of the
current limit (both integrate the currents the run applied). The image counts
its instructions per cycle (SysTick under -icount, its scale measured on a
known loop): over the input frames (the control step among them) and over the
host requests (their plan checks), turned into time at F MHz with the CPI
given (1.5 by default: a Cortex-M4 running from flash through the STM32's
accelerator; the assumption is printed with the figures).

The image is built first (./tandem build --target an386 --numeric N) unless
--no-build. Exit 0: outputs agree; 1: they do not; 2: bad input or a missing
build; 3: a step broke (the image's build, the host replay or QEMU failed or
timed out).
"""
import json
import shutil
import struct
import subprocess
import sys
import tempfile
from pathlib import Path

from tandem_tools import canlog, cli, exits, paths

QEMU_TIMEOUT_S = 600


def fail(msg, code=exits.BAD_INPUT):
    """the end of a replay that cannot go on: bad input (2, one line) or a failed step (1)"""
    if code == exits.BAD_INPUT:
        raise SystemExit(f"target-replay: {msg}")
    print(f"target-replay: {msg}", file=sys.stderr)
    sys.exit(code)


def frames_per_cycle(path):
    """[[(id, data bytes)], ...] from a replay's frames output"""
    blob, out, at = Path(path).read_bytes(), [], 0
    while at < len(blob):
        (n,) = struct.unpack_from("<I", blob, at)
        at += 4
        cyc = []
        for _ in range(n):
            fid, dlc = struct.unpack_from("<IB", blob, at)
            cyc.append((fid, blob[at + 8:at + 8 + dlc]))
            at += 16
        out.append(cyc)
    return out


def costs(path):
    """(counts per instruction measured, [(control, host, checking) per cycle])"""
    blob = Path(path).read_bytes()
    counts, instrs = struct.unpack_from("<II", blob, 0)
    vals = struct.unpack_from(f"<{(len(blob) - 8) // 4}I", blob, 8)
    return counts / instrs, list(zip(vals[0::3], vals[1::3], vals[2::3]))


def stream_param(path, name, default):
    blob = Path(path).read_bytes()
    _, n, _, _ = struct.unpack_from("<4I", blob, 0)
    for k in range(n):
        at = 16 + k * 56
        key = blob[at:at + 48].split(b"\0")[0].decode()
        if key == name:
            m, e = struct.unpack_from("<ii", blob, at + 48)
            return m * 10.0 ** e
    return default


def currents(cycles, db):
    msg = db.get_message_by_name("DRIVE_CMD")
    out = []
    for cyc in cycles:
        cmd = [msg.decode(d) for fid, d in cyc if fid == msg.frame_id]
        out.append((cmd[-1]["current1"], cmd[-1]["current2"]) if cmd else None)
    return out


def run(cmd, what, cwd=None, timeout=300):
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, timeout=timeout)
    except subprocess.TimeoutExpired:
        fail(f"{what} did not finish in {timeout} s", exits.BROKE)
    if p.returncode != 0:
        fail(f"{what} failed (rc {p.returncode}): {(p.stdout + p.stderr).strip()}",
             exits.BAD_INPUT if p.returncode == exits.BAD_INPUT else exits.BROKE)
    return p


def summary(vals):
    vals = sorted(vals)
    if not vals:
        return {"n": 0}
    return {"n": len(vals), "mean": sum(vals) / len(vals), "p99": vals[min(len(vals) - 1, int(0.99 * len(vals)))],
            "max": vals[-1]}


def replay(a):
    if not Path(a.log).is_file():
        fail(f"no log at '{a.log}'")
    if a.cpi <= 0 or a.mhz <= 0 or a.tolerance_pct < 0:
        fail("--cpi and --mhz must be positive, --tolerance-pct not negative")
    cli.writable(a.json, "--json")
    out = cli.text_out(a.json)
    if not a.no_build:
        print(f"target-replay: building the an386 image ({a.numeric}) ...", file=sys.stderr)
        run([str(paths.TANDEM), "build", "--target", "an386", "--numeric", a.numeric], "building the image",
            timeout=900)
    image = paths.target_build("an386", a.numeric) / "tandem_fw_an386.elf"
    host = paths.BUILD / "firmware" / f"tandem_fw_replay_{a.numeric}"
    for p, how in ((image, f"./tandem build --target an386 --numeric {a.numeric}"), (host, "./tandem build")):
        if not p.is_file():
            fail(f"{p} is missing: {how} builds it")
    qemu = shutil.which("qemu-system-arm")
    if not qemu:
        fail("qemu-system-arm is missing (Debian: apt-get install qemu-system-arm)")

    work = Path(a.keep) if a.keep else Path(tempfile.mkdtemp(prefix="tandem_target_replay_"))
    work.mkdir(parents=True, exist_ok=True)
    try:
        stream = work / "replay.in"
        export = [str(paths.HIL), "replay", a.log, "--export", str(stream)]
        run(export + (["--export-applied"] if a.numeric == "float" else []), "exporting the log's inputs")
        print(f"target-replay: replaying {a.log} ({a.numeric}) on the host ...", file=sys.stderr)
        run([str(host), str(stream), str(work / "host.frames")], "the host replay")
        print("target-replay: ... and on the emulated Cortex-M4 (qemu mps2-an386)", file=sys.stderr)
        run([qemu, "-M", "mps2-an386", "-nographic", "-monitor", "none", "-serial", "none",
             "-semihosting-config", "enable=on,target=native", "-icount", "shift=0", "-kernel", str(image)],
            "the emulated board's replay", cwd=work, timeout=QEMU_TIMEOUT_S)
        mine, theirs = frames_per_cycle(work / "replay.frames"), frames_per_cycle(work / "host.frames")
        per_count, cost = costs(work / "replay.cost")
        limit = stream_param(stream, "model.current_limit", 5.0)
    finally:
        if not a.keep:
            shutil.rmtree(work, ignore_errors=True)

    period_us = 1000.0 * canlog.dbc().get_message_by_name("SYNC").cycle_time  # the control period (the DBC's)
    res = {"log": a.log, "numeric": a.numeric, "cycles": len(theirs), "target_cycles": len(mine)}
    same = [m == t for m, t in zip(mine, theirs)]
    res["identical_cycles"] = sum(same)
    res["first_difference"] = next((k for k, s in enumerate(same) if not s), None)
    db = canlog.dbc()
    diffs = [max(abs(x[0] - y[0]), abs(x[1] - y[1])) for x, y in zip(currents(mine, db), currents(theirs, db))
             if x and y]
    res["max_current_diff_a"] = max(diffs, default=0.0)
    res["max_current_diff_pct"] = 100.0 * res["max_current_diff_a"] / limit
    scale = 1.0 / per_count  # instructions per SysTick count
    ctrl = [c * scale for c, _, chk in cost if not chk]
    sliced = [(c + h) * scale for c, h, chk in cost if chk]
    req = [h * scale for _, h, _ in cost if h]
    us = a.cpi / a.mhz
    res["instructions_per_count"] = scale
    res["control"] = summary(ctrl)
    res["checking"] = summary(sliced)  # cycles that carried a slice of a move's grasp check too
    res["host_request"] = summary(req)
    res["cycle_max"] = max([(c + h) * scale for c, h, _ in cost], default=0.0)
    res["cycle_max_us"] = res["cycle_max"] * us
    res["assumed"] = {"cpi": a.cpi, "mhz": a.mhz}
    res["control_max_us"] = res["control"]["max"] * us if ctrl else 0.0
    res["control_mean_us"] = res["control"]["mean"] * us if ctrl else 0.0
    res["host_request_max_us"] = res["host_request"]["max"] * us if req else 0.0
    if a.numeric == "fixed":
        ok = len(mine) == len(theirs) and all(same)
        verdict = (f"{res['identical_cycles']} of {len(theirs)} cycles identical byte for byte"
                   + ("" if ok else f" (first difference at cycle {res['first_difference']})"))
    else:
        ok = len(mine) == len(theirs) and res["max_current_diff_pct"] <= a.tolerance_pct
        verdict = (f"largest current difference {res['max_current_diff_a'] * 1000:.1f} mA "
                   f"({res['max_current_diff_pct']:.3f} % of {limit:g} A; tolerance {a.tolerance_pct} %)")
    res["ok"] = ok
    print(f"target replay of {a.log}, {a.numeric} build, Cortex-M4 (qemu) against the host: "
          f"{'AGREE' if ok else 'DIFFER'}: {verdict}", file=out)
    c = res["control"]
    print(f"  instructions per cycle (input frames, the step among them): mean {c['mean']:.0f}, p99 {c['p99']:.0f}, "
          f"max {c['max']:.0f} -> {res['control_mean_us']:.1f} us mean, {res['control_max_us']:.1f} us max "
          f"({100 * res['control_max_us'] / period_us:.1f} % of the {period_us:.0f} us period) "
          f"at {a.mhz:g} MHz, CPI {a.cpi:g} assumed", file=out)
    if sliced:
        k = res["checking"]
        print(f"  cycles with a slice of a move's grasp check: {k['n']}, max {k['max']:.0f} instructions -> "
              f"{k['max'] * us:.1f} us", file=out)
    print(f"  the busiest cycle: {res['cycle_max']:.0f} instructions -> {res['cycle_max_us']:.1f} us "
          f"({100 * res['cycle_max_us'] / period_us:.1f} % of the period)", file=out)
    if a.json:
        cli.write_json(a.json, res, "target-replay")
    return 0 if ok else 1



def add_parser(sub):
    p = cli.add_parser(sub, "target-replay", __doc__)
    p.add_argument("log", help="a HIL run's LCM log (./tandem hil run ... --log FILE)")
    p.add_argument("--numeric", choices=["fixed", "float"], default="fixed")
    cli.add_json(p, "the figures")
    p.add_argument("--cpi", type=float, default=1.5, help="cycles per instruction assumed for the time (1.5)")
    p.add_argument("--mhz", type=float, default=170.0, help="the board's core clock (170 MHz, STM32G474)")
    p.add_argument("--tolerance-pct", type=float, default=0.5,
                   help="float build: largest current difference, %% of the current limit (0.5)")
    p.add_argument("--keep", metavar="DIR", help="keep the stream and the outputs in this folder")
    p.add_argument("--no-build", action="store_true", help="use the image as it is (default: build it first)")
    p.set_defaults(func=replay)
