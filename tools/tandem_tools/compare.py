"""Table 3.1 measured: every cooperative law (ctl.law) on the same scenarios,
the same testbed, the same seeds, judged from the outside (the HIL's report
and the plant's truth in the run's log), and the cost of each law on the
fixed-point build (instructions per control cycle on the emulated
Cortex-M4, target-replay). docs/laws.md says what each law is and
how they are tuned."""
import json
import os
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from tandem_tools import figures, lcmlog
from tandem_tools.sweep import HIL, OUTCOMES, SCENARIOS, hil_run, reason

# name, ctl.law, what it is, the model.* values it reads (what calibration must give it)
LAWS = [
    ("elastic", 0, "3.6: hand targets from the springs, both arms equal",
     ["M", "W1", "W2", "k1", "k2", "c1", "c2"]),
    ("rigid", 1, "3.5: the rigid-arm law, springs ignored", ["M", "W1", "W2"]),
    ("virtual-target", 2, "3.2.2 (1) [Kurono 1975]: PD toward targets inside the payload", ["W1", "W2", "k1", "k2"]),
    ("leader-follower", 3, "3.2.2 (2) [Nakano 1974, Ishida 1977]: arm 1 position, arm 2 force", ["W1", "W2", "k1", "k2"]),
    ("leader-follower-kim", 4, "(2) with the leader's internal-force offset cancelled [Kim 1990]",
     ["W1", "W2", "k1", "k2"]),
    ("leader-follower-traj", 5, "3.4.2 ex. 2: the follower also on the trajectory (allocation 1)",
     ["M", "W1", "W2", "k1", "k2", "c1", "c2"]),
]
LAW_NAMES = [l[0] for l in LAWS]
# every law also compensates rail friction (model.viscous*, model.coulomb*) and converts force to current
# (model.force_per_amp), as the servo does for all of them: counted in no law's column
SCENARIO_SET = ["transport", "disturbed-transport", "step-force", "insert"]
TUNING = ("one servo for every law: each arm's loop has the designed arm poles with its spring counted in "
          "(K_pi = W_i K_pid - k_i, K_vi = W_i K_vid, eq. 3-41); a law that closes a loop on the payload has the "
          "designed payload poles (eq. 3-41; the rigid law's gains by eq. 3-24); the same observers, friction "
          "compensation, pre-flight and fault reactions; no gain tuned on a scenario")


def law_number(name):
    for n, i, _, _ in LAWS:
        if n == name:
            return i
    raise ValueError(f"unknown law '{name}' (one of {', '.join(LAW_NAMES)})")


def action_start(events):
    """when the scenario acts: its first event after the stand is removed (else after it)"""
    t_stand = None
    for t, kind, text in events:
        if kind == "scenario" and text.startswith("stand removed"):
            t_stand = t
        elif kind == "scenario" and t_stand is not None:
            return t
    return t_stand


# the report's figures a row carries (figures.csv); the rest of a row compare measures on the log itself
REPORTED = [figures.name(n) for n in ("max_tracking_error_m", "rms_tracking_error_m", "residual_vibration_m",
                                      "payload_settle_s", "expected_payload_settle_s", "steady_deviation_m",
                                      "expected_deviation_m", "contact_force_n", "expected_contact_force_n")]


def truth_figures(log, f_in):
    """figures from the plant's truth after the scenario acts: the internal force (F_1 - F_2) / 2 against the
    set squeeze (one definition for every law, whatever its allocation), the peak motor current, the lowest
    pad force, whether the payload sagged out of the grasp (|z_m| > 1 cm, as the payload sensor sees it)"""
    msgs, stamps = lcmlog.read(log)
    ev = [(m.utime * 1e-6, m.kind, m.text) for m in msgs.get("TANDEM_EVENT", [])]
    tr = lcmlog.table(msgs.get("TANDEM_TRUTH", []))
    if not tr:
        return {}
    t = tr["utime"] * 1e-6
    t0 = action_start(ev)
    out = {"slipped": bool(np.any(np.abs(tr["z_m"]) > 0.01))}
    if t0 is None:
        return out
    w = t >= t0
    dev = (tr["f1"][w] - tr["f2"][w]) / 2 - f_in
    out.update({
        "action_s": t0,
        "internal_force_max_dev_n": float(np.max(np.abs(dev))),
        "internal_force_rms_dev_n": float(np.sqrt(np.mean(dev ** 2))),
        "peak_current_a": float(max(np.max(np.abs(tr["i1"][w])), np.max(np.abs(tr["i2"][w])))),
        "min_pad_force_n": float(min(np.min(tr["n1"][w]), np.min(tr["n2"][w]))),
    })
    return out


def run_one(scenario, law, sets, d, numeric="fixed", seed=1):
    """one HIL run of scenario under law: its row"""
    tag = f"{scenario}.{law}"
    rep, log = Path(d) / f"{tag}.json", Path(d) / f"{tag}.lcm"
    cmd = [str(HIL), "run", str(SCENARIOS / f"{scenario}.scn"), "--bus", "inproc", "--numeric", numeric,
           "--seed", str(seed), "--quiet", "--report", str(rep), "--log", str(log), "--set", f"ctl.law={law}"]
    for s in sets:
        cmd += ["--set", s]
    rc, text, report = hil_run(cmd, rep)
    row = {"scenario": scenario, "law": law, "rc": rc, "outcome": OUTCOMES.get(rc, f"exit {rc}"),
           "reason": reason(rc, report, text), "payload_dropped": bool(report.get("payload_dropped", False)),
           "final_mode": report.get("final_mode", ""), "log": str(log)}
    fig = report.get("figures") or {}
    for k in REPORTED:
        if isinstance(fig.get(k), (int, float)):
            row[k] = fig[k]
    if rc in (0, 1) and log.exists():
        f_in = next((float(s.split("=", 1)[1]) for s in sets if s.startswith("ctl.f_in=")), default_f_in())
        row.update(truth_figures(log, f_in))
    if row.get("slipped") or row["payload_dropped"]:
        row["outcome"] = "lost grasp"
    return row


def default_f_in():
    from tandem_tools.sweep import schema
    return float(schema()["ctl.f_in"][1])


def cost(log, d, build=True):
    """instructions per control cycle of the law on the emulated Cortex-M4 (fixed build), from its transport
    run; None where the image or QEMU cannot run here. build: make the image first (once per compare)"""
    out = Path(d) / (Path(log).stem + ".target.json")
    p = subprocess.run([sys.executable, "-m", "tandem_tools", "target-replay", str(log), "--numeric", "fixed",
                        "--json", str(out), *([] if build else ["--no-build"])], capture_output=True, text=True,
                       timeout=900)
    if p.returncode != 0 or not out.exists():
        return None
    j = json.loads(out.read_text())
    c = j.get("control") or {}
    return {"step_mean_instr": c.get("mean"), "step_max_instr": c.get("max"), "step_max_us": j.get("control_max_us"),
            "agree": bool(j.get("ok"))}


def compare(scenarios, laws, sets=(), jobs=2, with_cost=True, workdir=None, progress=None):
    """every law on every scenario: rows, and the cost per law"""
    d = workdir or tempfile.mkdtemp(prefix="tandem-compare-")
    os.makedirs(d, exist_ok=True)
    pairs = [(s, l) for s in scenarios for l in laws]
    rows = []
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as ex:
        futs = [ex.submit(run_one, s, l, list(sets), d) for s, l in pairs]
        for n, f in enumerate(futs, 1):
            rows.append(f.result())
            if progress:
                progress(n, len(futs), rows[-1])
    costs = {}
    if with_cost:
        for l in laws:
            r = next((r for r in rows if r["law"] == l and r["scenario"] == scenarios[0] and r["rc"] in (0, 1)), None)
            costs[l] = cost(r["log"], d, build=not any(costs.values())) if r else None
    return {"rows": rows, "cost": costs, "workdir": d, "tuning": TUNING, "sets": list(sets)}
