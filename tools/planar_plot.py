#!/usr/bin/env python3
"""Plots of the planar reproduction in the manner of the thesis's Figs 3.20-3.30.

  planar_plot.py SIM CSV_DIR OUT_DIR
"""
import sys
from pathlib import Path

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

DIRS = [("x", "m"), ("y", "m"), ("phi", "rad")]


def load(path):
    return np.genfromtxt(path, delimiter=",", names=True)


def errors(d, out, title, fig):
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


def main(sim, src, dst):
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
    for m in made:
        print(f"plot: {dst / m}")


if __name__ == "__main__":
    if len(sys.argv) != 4:
        print(__doc__)
        sys.exit(2)
    main(*sys.argv[1:])
