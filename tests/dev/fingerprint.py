"""A behaviour fingerprint of the HIL and the controller, for a change that
must not change behaviour (a refactor): every scenario on four testbeds in
both numeric builds, and three other laws, each run's controller frames and
HIL frames (hashed), figures, report fields and derived sizes.

  .venv/bin/python tests/dev/fingerprint.py record before.json      (on the old tree)
  .venv/bin/python tests/dev/fingerprint.py record after.json       (on the new one)
  .venv/bin/python tests/dev/fingerprint.py compare before.json after.json

compare prints every difference and exits 1 where there is one; a kind's
derived lines may drop the lines of quantities the kind does not use.
"""
import argparse
import hashlib
import json
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from tandem_tools import lcmlog, paths

TESTBEDS = {
    "default": [],
    # the before-stop check's testbed: a light payload on stiff springs, other gains, squeeze and allocation
    "alt": ["plant.payload_mass=0.15", "plant.k1=2500", "plant.k2=4000", "plant.c1=1", "plant.c2=3", "ctl.kpmd=2500",
            "ctl.kvmd=100", "ctl.kp1d=40000", "ctl.kv1d=400", "ctl.kp2d=40000", "ctl.kv2d=400", "ctl.f_in=4",
            "ctl.alloc=0.6"],
    "soft": ["plant.k1=500", "plant.k2=600", "plant.payload_mass=0.4", "plant.coulomb=0.5"],
    "stiff": ["plant.k1=3000", "plant.k2=2500", "plant.payload_mass=0.3", "ctl.f_in=6", "ctl.alloc=0.3"],
}
LAWS = [("transport", "virtual-target"), ("transport", "leader-follower"), ("insert", "virtual-target")]
DRIVE_CMD = 0x200


def jobs():
    out = [(s, tb, num, sets) for tb, sets in TESTBEDS.items() for s in paths.scenario_names() for num in ("float", "fixed")]
    out += [(s, "law-" + law, num, [f"ctl.law={law}"]) for s, law in LAWS for num in ("float", "fixed")]
    return out


def one(job, d):
    name, tb, num, sets = job
    tag = f"{name}.{tb}.{num}"
    log, rep = Path(d) / f"{tag}.lcm", Path(d) / f"{tag}.json"
    cmd = [str(paths.HIL), "run", str(paths.SCENARIOS / f"{name}.scn"), "--bus", "inproc", "--numeric", num,
           "--log", str(log), "--report", str(rep), "--quiet"] + [w for s in sets for w in ("--set", s)]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    h = {k: hashlib.sha256() for k in ("ctl", "drive", "hil")}
    events = []
    if log.exists():
        msgs, _ = lcmlog.read(log)
        for f in msgs.get("TANDEM_CAN", []):
            b = f"{f.utime}:{f.id}:{f.dlc}:{bytes(f.data[:f.dlc]).hex()}".encode()
            h["ctl" if f.dir == 1 else "hil"].update(b)
            if f.dir == 1 and f.id == DRIVE_CMD:
                h["drive"].update(b)
        events = [(e.utime, e.kind, e.text) for e in msgs.get("TANDEM_EVENT", [])]
    r = json.loads(rep.read_text()) if rep.exists() else {}
    r.pop("wall_s", None)
    return tag, {"rc": p.returncode, **{k: v.hexdigest() for k, v in h.items()}, "report": r, "events": events}


def record(out):
    with tempfile.TemporaryDirectory() as d, ThreadPoolExecutor(2) as ex:
        res = {}
        for tag, v in ex.map(lambda j: one(j, d), jobs()):
            res[tag] = v
            print(f"{tag}: exit {v['rc']}, DRIVE_CMD {v['drive'][:12]}", file=sys.stderr, flush=True)
    Path(out).write_text(json.dumps(res, indent=1, sort_keys=True))
    return 0


def compare(a_path, b_path):
    a, b = json.loads(Path(a_path).read_text()), json.loads(Path(b_path).read_text())
    bad = []
    for tag in sorted(set(a) | set(b)):
        if tag not in a or tag not in b:
            bad.append(f"{tag}: in one only")
            continue
        x, y = a[tag], b[tag]
        bad += [f"{tag}: {k} differs" for k in ("rc", "ctl", "drive", "hil") if x[k] != y[k]]
        rx, ry = x["report"], y["report"]
        bad += [f"{tag}: report {k} differs" for k in sorted(set(rx) | set(ry)) if k != "derived" and rx.get(k) != ry.get(k)]
        # the derived lines: the new ones a subsequence of the old (a kind may drop what it does not use)
        old, new = rx.get("derived", []), ry.get("derived", [])
        it = iter(old)
        if not all(line in it for line in new):
            bad.append(f"{tag}: derived lines not those of before: {sorted(set(new) - set(old))}")
        ex = [e for e in x["events"] if e[1] != "derived"]
        ey = [e for e in y["events"] if e[1] != "derived"]
        if ex != ey:
            bad.append(f"{tag}: events differ")
    for line in bad:
        print(line)
    print(f"{len(a)} runs compared, {len(bad)} differences")
    return 1 if bad else 0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="what", required=True)
    sub.add_parser("record").add_argument("out")
    c = sub.add_parser("compare")
    c.add_argument("before")
    c.add_argument("after")
    a = ap.parse_args()
    return record(a.out) if a.what == "record" else compare(a.before, a.after)


if __name__ == "__main__":
    sys.exit(main())
