"""./tandem sweep SPEC: many HIL runs over parameter sets, seeds and numeric
builds, on Dask (a local cluster by default, a running scheduler with
--scheduler ADDRESS), as one table and a summary.

A spec is a TOML file:

    scenarios = ["transport", "vibration"]     # or "all"
    numeric = ["float", "fixed"]               # each run in each build; "alternate": one per draw, in turn
    seeds = [1, 2]                             # or a count: seeds = 3 (1, 2, 3)
    draws = 20                                 # parameter sets drawn at random (0: the grid of [params] lists)
    draw_seed = 20261215                       # the draw is reproducible
    squeeze = [0.1, 0.9]                       # ctl.f_in drawn between what friction needs (0) and what
                                               # the springs' travel allows (1), for the drawn testbed
    gains = "designed"                         # ./tandem design's gains for each drawn testbed (no [poles]);
                                               # "drawn" (the default): [poles], else params.csv's
                                               # (top-level keys come before the first [table])
    [params]
    "plant.k1" = { range = [300, 5000], log = true }
    "plant.k2" = "schema"                      # drawn from params.csv's [min, max]
    "ctl.alloc" = { values = [-1, 0.3, 0.5] }
    "plant.payload_mass" = 0.3                 # fixed
    "plant.seed" = { range = [1, 1000000] }    # a range in whole numbers draws whole numbers
    [poles]                                    # gains drawn as designed poles (natural frequency, damping)
    payload = { omega = [10, 60], zeta = [0.7, 1.5] }
    arms = { omega = [80, 200], zeta = [0.8, 1.2] }

Each run is `tandem_hil run` in-process (deterministic per seed, so the table
is the same wherever it ran); its row holds the parameters, the outcome
(passed, failed, refused, broke, bad-input), the reason and the figures.
Workers of a running scheduler need only this build at the same path (and
numpy): the run function travels to them by value.
"""
import csv
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from tandem_tools import exits, paths
# the spec, read and checked whole (sweep_spec.py; used here as sweep.load_spec, sweep.SpecError, ...)
from tandem_tools.sweep_spec import MAX_RUNS, SpecError, check_spec, load_spec, schema  # noqa: F401

HIL, SCENARIOS = paths.HIL, paths.SCENARIOS
OUTCOMES = {exits.OK: "passed", exits.FAILED: "failed", exits.BAD_INPUT: "bad-input", exits.BROKE: "broke",
            exits.REFUSED: "refused"}


def parameter_sets(spec):
    """The parameter sets of a spec: a list of {name: value} (numbers as text)."""
    sch = schema()
    rng = np.random.default_rng(spec["draw_seed"])

    def draw(name, v):
        if not isinstance(v, dict) and v != "schema":
            return v
        if isinstance(v, dict) and "values" in v:
            return v["values"][int(rng.integers(len(v["values"])))]
        lo, hi, log = (*v["range"], v.get("log", False)) if isinstance(v, dict) else (
            sch[name][2], sch[name][3], sch[name][2] > 0 and sch[name][3] / sch[name][2] > 100)
        if isinstance(lo, int) and isinstance(hi, int) and not log:  # a range in whole numbers draws them
            return int(rng.integers(lo, hi + 1))
        return float(math.exp(rng.uniform(math.log(lo), math.log(hi)))) if log else float(rng.uniform(lo, hi))

    def poles(sets):
        for which, keys in (("payload", [("ctl.kpmd", "ctl.kvmd")]),
                            ("arms", [("ctl.kp1d", "ctl.kv1d"), ("ctl.kp2d", "ctl.kv2d")])):
            if which in spec["poles"]:
                p = spec["poles"][which]
                w = float(math.exp(rng.uniform(*np.log(p["omega"]))))
                z = float(rng.uniform(*p["zeta"]))
                for kp, kv in keys:  # s^2 + 2 zeta w s + w^2
                    sets[kp], sets[kv] = w * w, 2 * z * w
        return sets

    def value(sets, name):
        return float(sets[name]) if name in sets else sch[name][1]

    def squeeze(sets):
        """ctl.f_in between what friction needs to carry the weight with the
        safety factor and the margin, and what the springs' travel allows"""
        if spec["squeeze"] is None:
            return sets
        m, mu, g = value(sets, "plant.payload_mass"), value(sets, "plant.mu"), value(sets, "plant.gravity")
        f_min = value(sets, "ctl.friction_safety") * m * g / (2 * mu) + value(sets, "ctl.grasp_margin")
        travel = min(value(sets, "ctl.fault_defl"), value(sets, "plant.spring_travel")) - value(sets, "ctl.defl_margin")
        f_max = min(value(sets, "plant.k1"), value(sets, "plant.k2")) * travel
        u = float(rng.uniform(*spec["squeeze"]))
        f = f_min + u * (f_max - f_min) if f_max > f_min else f_min
        sets["ctl.f_in"] = min(max(f, sch["ctl.f_in"][2]), sch["ctl.f_in"][3])
        return sets

    def gains(sets):
        return designed(sets) if spec.get("gains") == "designed" else sets

    if spec["draws"]:
        return [gains(squeeze(poles({n: draw(n, v) for n, v in spec["params"].items()})))
                for _ in range(spec["draws"])]
    grid = [{}]
    for n, v in spec["params"].items():
        vals = v["values"] if isinstance(v, dict) else [v]
        grid = [dict(g, **{n: x}) for g in grid for x in vals]
    return [gains(squeeze(poles(g))) for g in grid]


def designed(sets):
    """a parameter set with ./tandem design's gains for its testbed (model.* follows plant.*, as in a run
    without --model nominal); where the design finds none, the set as it is: the controller's pre-flight
    then judges params.csv's gains (design_refusal says why the design found none)"""
    from tandem_tools.commands import design
    g, _ = design.gains_for(design_model(sets))
    return dict(sets, **g) if g else sets


def design_model(sets):
    """the model ./tandem design takes for a parameter set: model.* following its plant.*"""
    from tandem_tools.offnominal import truth_values
    from tandem_tools import paramcsv
    m = dict(paramcsv.defaults(), **{k: float(v) for k, v in sets.items()})
    m.update(truth_values(base={k: float(v) for k, v in sets.items() if k.startswith("plant.")}))
    return m


def design_refusal(sets):
    """the rules ./tandem design finds no gains for on a parameter set by (empty: it found some)"""
    from tandem_tools.commands import design
    return [rule for rule, _ in design.gains_for(design_model(sets))[1]]


def runs(spec):
    """Every run of a spec, in a fixed order: (run, draw, scenario, numeric, seed, params)."""
    out = []
    for d, ps in enumerate(parameter_sets(spec)):
        builds = [("float", "fixed")[d % 2]] if spec["numeric"] == "alternate" else spec["numeric"]
        for scn in spec["scenarios"]:
            for num in builds:
                for seed in spec["seeds"]:
                    out.append(dict(run=len(out), draw=d, scenario=scn, numeric=num, seed=seed, params=ps))
    return out


def fmt(v):
    return repr(float(v)) if isinstance(v, float) else str(v)


def run_one(r, hil=str(HIL), scenarios=str(SCENARIOS), served=True):
    """One HIL run (on a worker): its row. served: on the worker's kept `tandem_hil serve` (served_run),
    else a process of its own"""
    with tempfile.TemporaryDirectory() as d:
        rep = Path(d) / "r.json"
        cmd = [hil, "run", f"{scenarios}/{r['scenario']}.scn", "--bus", "inproc", "--numeric", r["numeric"],
               "--seed", str(r["seed"]), "--quiet", "--report", str(rep)]
        for k, v in r["params"].items():
            cmd += ["--set", f"{k}={fmt(v)}"]
        t0 = time.monotonic()
        rc, text, report = (served_run if served else hil_run)(cmd, rep)
    row = {k: r[k] for k in ("run", "draw", "scenario", "numeric", "seed")}
    row.update({f"param.{k}": v for k, v in r["params"].items()})
    row["outcome"] = OUTCOMES.get(rc, f"exit {rc}")
    row["reason"] = reason(rc, report, text)
    row["payload_dropped"] = bool(report.get("payload_dropped", False))
    row["final_mode"] = report.get("final_mode", "")
    row["wall_s"] = round(time.monotonic() - t0, 3)
    for k, v in (report.get("figures") or {}).items():
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            row[f"fig.{k}"] = v
    return row


def hil_run(cmd, report_path, timeout=600):
    """one tandem_hil command: its exit status, its output and its JSON report ({} where it wrote none)"""
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        rc, text = p.returncode, p.stdout + p.stderr
    except subprocess.TimeoutExpired:
        rc, text = 3, f"timed out after {timeout} s"
    return rc, text, read_report(report_path)


def read_report(path):
    return json.loads(Path(path).read_text()) if Path(path).exists() else {}


def served_run(cmd, report_path, timeout=600):
    """as hil_run, on a `tandem_hil serve` process that this process and thread keep for every run after
    it (no process start, linking and set-up per run), one per build of the program (a rebuild starts a
    new one). The servers live in sys.modules: this function travels to a worker by value, where a module
    global would not outlast the run."""
    import selectors
    import threading
    import types
    reg = sys.modules.get("_tandem_hil_serve")
    if reg is None:
        reg = sys.modules["_tandem_hil_serve"] = types.ModuleType("_tandem_hil_serve")
        reg.servers = {}
    st = os.stat(cmd[0])
    key = (cmd[0], st.st_ino, st.st_mtime_ns, threading.get_ident())
    srv = reg.servers.get(key)
    if srv is None or srv.poll() is not None:
        srv = reg.servers[key] = subprocess.Popen([cmd[0], "serve"], stdin=subprocess.PIPE,
                                                  stdout=subprocess.PIPE, text=True)
    line, answered = "", False
    try:
        srv.stdin.write(json.dumps(cmd[1:]) + "\n")
        srv.stdin.flush()
        with selectors.DefaultSelector() as sel:
            sel.register(srv.stdout, selectors.EVENT_READ)
            answered = bool(sel.select(timeout))
            if answered:
                line = srv.stdout.readline()
    except OSError:  # the server is gone (its stdin closed)
        answered = True
    if line:
        reply = json.loads(line)
        return reply["rc"], reply["text"], read_report(report_path)
    # no answer: the server died with the run (what it printed went with it) or the run timed out; the
    # next run starts a new server
    del reg.servers[key]
    if not answered:
        srv.kill()
        srv.wait()
        return 3, f"timed out after {timeout} s", {}
    srv.wait()
    # the run again in a process of its own (runs are deterministic), whose exit and output say what
    # happened
    return hil_run(cmd, report_path, timeout)


def reason(rc, report, text):
    if rc == 0:
        return ""
    if report.get("refusals"):
        return report["refusals"][0]
    fails = [l.strip()[4:].strip() for l in text.splitlines() if l.strip().startswith("FAIL")]
    if fails:
        return fails[0]
    lines = [l for l in text.strip().splitlines() if l.strip()]
    return lines[-1] if lines else f"exit {rc}"


def client_for(scheduler, workers):
    import logging
    from dask.distributed import Client, LocalCluster
    logging.getLogger("distributed").setLevel(logging.CRITICAL)  # its shutdown chatter is not ours
    if scheduler:
        import re
        if not re.fullmatch(r"(tcp|tls|inproc|ucx|ws|wss)://[^\s/]+(:\d+)?", scheduler):
            raise SpecError(f"--scheduler wants a Dask scheduler's address, tcp://HOST:PORT, not '{scheduler}'")
        try:
            return Client(scheduler, timeout=30), None
        except Exception as e:  # whatever answers there is not a scheduler (an HTTP server's reply ends in numpy)
            raise SpecError(f"the scheduler {scheduler} did not answer as a Dask scheduler does ({type(e).__name__}: "
                            f"{str(e).splitlines()[0] if str(e) else 'no reason given'})")
    cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=50)
    return Client(cluster), cluster


class _Run:
    """A task of a few runs as a self-contained pickle: unpickling it
    (pickle.loads, on a worker) runs them and gives their rows. The run
    function travels by value, so neither the scheduler nor a worker started
    anywhere needs this package; a worker needs the build at the same path."""

    def __init__(self, r, served):
        self.r, self.served = r, served

    def __reduce__(self):
        return run_many, (self.r, str(HIL), str(SCENARIOS), self.served)


def run_many(rs, hil, scenarios, served):
    """runs one after another on a worker: their rows"""
    return [run_one(r, hil, scenarios, served) for r in rs]


def packed(rs, served=True):
    import cloudpickle
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    return cloudpickle.dumps(_Run(rs, served))


def chunks(todo, workers):
    """the runs in tasks of a few: fewer tasks for the scheduler to hand out (a run takes tens of
    milliseconds, about what the scheduler and the client spend on a task), yet eight tasks a worker or
    more, so that the last ones still spread"""
    k = max(1, min(8, len(todo) // (8 * max(1, workers))))
    return [todo[i:i + k] for i in range(0, len(todo), k)]


def run_spec(spec, scheduler=None, workers=0, progress=None):
    """Run every run of spec on Dask; the rows, in run order."""
    client, cluster = client_for(scheduler, workers)
    try:
        return run_on(client, spec, progress)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_on(client, spec, progress=None, served=True):
    """every run of spec on a Dask client's workers; the rows, in run order"""
    import pickle
    from dask.distributed import as_completed
    todo = runs(spec)
    workers = max(1, len(client.scheduler_info().get("workers", {})))
    futures = client.map(pickle.loads, [packed(c, served) for c in chunks(todo, workers)], pure=False)
    rows, t0 = [], time.monotonic()
    for fut in as_completed(futures):
        rows.extend(fut.result())
        if progress:
            progress(len(rows), len(todo), time.monotonic() - t0)
    return sorted(rows, key=lambda r: r["run"])


def write_table(rows, path):
    cols = []
    for r in rows:
        cols += [k for k in r if k not in cols]
    path = Path(path)
    if path.suffix == ".parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq
        pq.write_table(pa.table({c: [r.get(c) for r in rows] for c in cols}), str(path))
        return
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        for r in rows:
            w.writerow({c: fmt(r[c]) if c in r else "" for c in cols})


def summary(rows):
    """Per scenario: counts of each outcome, and the reasons of the refusals and failures."""
    out = {}
    for r in rows:
        s = out.setdefault(r["scenario"], {"runs": 0, "passed": 0, "refused": 0, "failed": 0, "other": 0,
                                           "reasons": {}})
        s["runs"] += 1
        key = r["outcome"] if r["outcome"] in ("passed", "refused", "failed") else "other"
        s[key] += 1
        if key != "passed":
            why = short_reason(r["reason"])
            s["reasons"][f"{key}: {why}"] = s["reasons"].get(f"{key}: {why}", 0) + 1
    return out


def summary_text(s):
    """The summary as a table: a line per scenario, the reasons under it."""
    lines = [f"{'scenario':<22}{'runs':>6}{'passed':>8}{'refused':>9}{'failed':>8}{'other':>7}"]
    for scn, c in s.items():
        lines.append(f"{scn:<22}{c['runs']:>6}{c['passed']:>8}{c['refused']:>9}{c['failed']:>8}{c['other']:>7}")
        for why, k in sorted(c["reasons"].items(), key=lambda kv: -kv[1]):
            lines.append(f"    {k:>4} x {why}")
    return "\n".join(lines)


def short_reason(text):
    """A reason without its numbers, so that like reasons count together."""
    import re
    text = re.sub(r"refused: (MODE|MOVE|INSERT|STEP|PARAM_WRITE) [-0-9.e]+: ", r"\1: ", text)
    return re.sub(r"[-+]?\d+(\.\d+)?(e[-+]?\d+)?", "#", text)[:120]
