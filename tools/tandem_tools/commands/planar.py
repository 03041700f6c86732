"""The thesis's planar two-arm simulation (Sim I-IV), with its plots.

The thesis's planar two-arm simulation (3.7): Sim I vibration, II
transport, III disturbed transport, IV step force; figures against the
designed error system, and plots in the manner of its Figs 3.20-3.30.

  planar run sim1 --plot out/       the run, its figures, and the plots in out/
  planar run sim2 --json r.json     the figures as JSON (- for stdout)
"""
import subprocess
from pathlib import Path

from tandem_tools import cli, exits, paths

DIRS = [("x", "m"), ("y", "m"), ("phi", "rad")]


def load(path):
    import numpy as np
    return np.genfromtxt(path, delimiter=",", names=True)


def errors(d, out, title, fig):
    plt = pyplot()
    f, ax = plt.subplots(2, 3, figsize=(12, 6), sharex=True)
    for k, (n, u) in enumerate(DIRS):
        # Fig. 3.20 plots the arms' displacement from their targets, x_i - x_id
        ax[0, k].plot(d["t"], -d[f"e1{n}"], label="arm 1")
        ax[0, k].plot(d["t"], -d[f"e2{n}"], "--", label="arm 2")
        ax[0, k].set_title(f"arms, {n} [{u}]")
        ax[1, k].plot(d["t"], d[f"e{n}"], color="C3")
        ax[1, k].set_title(f"object error x_md - x_m, {n} [{u}]")
        ax[1, k].set_xlabel("t [s]")
        for a in ax[:, k]:
            a.grid(True, alpha=0.3)
    ax[0, 0].legend()
    f.suptitle(title + f" ({fig})")
    f.tight_layout()
    f.savefig(out)
    plt.close(f)


def tracking(d, out, title, fig):
    plt = pyplot()
    f, ax = plt.subplots(1, 3, figsize=(12, 3.5))
    for k, (n, u) in enumerate(DIRS):
        ax[k].plot(d["t"], d[f"{n}md"], label="target")
        ax[k].plot(d["t"], d[f"{n}m"], "--", label="object")
        ax[k].set_title(f"{n} [{u}]")
        ax[k].set_xlabel("t [s]")
        ax[k].grid(True, alpha=0.3)
    ax[0].legend()
    f.suptitle(title + f" ({fig})")
    f.tight_layout()
    f.savefig(out)
    plt.close(f)


def plots(sim, src, dst):
    """the PNGs of a run from its CSV files in src, into dst; their paths"""
    plt = pyplot()
    src, dst = Path(src), Path(dst)
    dst.mkdir(parents=True, exist_ok=True)
    made = []
    if sim == "sim1":
        errors(load(src / "sim1.csv"), dst / "sim1_errors.png", "Sim I: errors die out as designed", "Figs 3.20, 3.21")
        made.append("sim1_errors.png")
    elif sim in ("sim2", "sim3"):
        d = load(src / f"{sim}.csv")
        label = "Sim II: transport" if sim == "sim2" else "Sim III: disturbed transport"
        tracking(d, dst / f"{sim}_tracking.png", label, "Fig. 3.24" if sim == "sim2" else "Fig. 3.26")
        errors(d, dst / f"{sim}_errors.png", label, "Figs 3.27, 3.28" if sim == "sim3" else "errors")
        made += [f"{sim}_tracking.png", f"{sim}_errors.png"]
    else:
        f, ax = plt.subplots(1, 3, figsize=(12, 3.5))
        for k, (n, u) in enumerate(DIRS):
            d = load(src / f"sim4_{n}.csv")
            ax[k].plot(d["t"], d[f"{n}m"] - d[f"{n}md"], label="object deviation")
            ax[k].plot(d["t"], d[f"d1{n}"], "--", label="arm 1 spring deflection")
            ax[k].set_title(f"step force along {n} [{u}]")
            ax[k].set_xlabel("t [s]")
            ax[k].grid(True, alpha=0.3)
        ax[0].legend()
        f.suptitle("Sim IV: step force, set compliance (Fig. 3.30)")
        f.tight_layout()
        f.savefig(dst / "sim4_step.png")
        plt.close(f)
        made.append("sim4_step.png")
    return [dst / m for m in made]



def pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


SIMS = ["sim1", "sim2", "sim3", "sim4"]


def run(a):
    cmd = [str(paths.PLANAR), "run", a.sim] + (["--json", a.json] if a.json else [])
    if not a.plot:
        return subprocess.call(cmd)
    try:
        Path(a.plot).mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise SystemExit(f"planar: --plot {a.plot}: cannot make that folder ({e.strerror})")
    rc = subprocess.call(cmd + ["--csv", a.plot])
    if rc == exits.BAD_INPUT:
        return rc
    for png in plots(a.sim, a.plot, a.plot):
        print(f"plot: {png}")
    return rc


def add_parser(sub):
    p = cli.add_parser(sub, "planar", __doc__)
    verbs = p.add_subparsers(dest="what", metavar="WHAT", required=True)
    r = verbs.add_parser("run", help="one of the thesis's planar simulations, with its figures")
    r.add_argument("sim", choices=SIMS, help="sim1 vibration, sim2 transport, sim3 disturbed transport, "
                   "sim4 step force")
    cli.add_json(r, "the figures")
    r.add_argument("--report", dest="json", metavar="FILE", help="the same as --json FILE")
    r.add_argument("--plot", metavar="DIR", help="the plots (PNG) and the runs' CSV")
    r.set_defaults(func=run)
