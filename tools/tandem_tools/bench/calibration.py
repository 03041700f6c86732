"""The calibration benchmark (./tandem bench): a 60 s identify log fitted by
tandem_calibrate on Ceres, and the same residuals (the terms it writes with
--regressors, the same scales, bounds, two passes and Huber loss) solved with
scipy.optimize.least_squares, timed side by side, both held against the truth.
"""
import json
import math
import os
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from tandem_tools import paths
from tandem_tools.offnominal import NOMINAL, TRUTH, sets, truth_values

KEYS = ["model.W1", "model.k1", "model.c1", "model.viscous1", "model.coulomb1",
        "model.W2", "model.k2", "model.c2", "model.viscous2", "model.coulomb2", "model.M"]
def design(reg, scale):
    """the whitening-free design matrix and targets of all three channels"""
    r = reg
    ok = [r["ok1"] > 0, r["ok2"] > 0, r["okm"] > 0]
    rows, ys, ch = [], [], []
    for i in (0, 1):
        n = int(ok[i].sum())
        A = np.zeros((n, 11))
        for j, term in enumerate(("a", "d", "dd", "v", "s")):
            A[:, 5 * i + j] = r[f"{term}{i + 1}"][ok[i]] * scale[5 * i + j]
        rows.append(A), ys.append(r[f"u{i + 1}"][ok[i]]), ch.append(np.full(n, i))
    m = ok[2]
    A = np.zeros((int(m.sum()), 11))
    A[:, 10] = r["am"][m] * scale[10]
    for i in (0, 1):
        A[:, 5 * i + 1] = -r[f"d{i + 1}"][m] * scale[5 * i + 1]
        A[:, 5 * i + 2] = -r[f"dd{i + 1}"][m] * scale[5 * i + 2]
    rows.append(A), ys.append(np.zeros(len(A))), ch.append(np.full(len(A), 2))
    return np.vstack(rows), np.concatenate(ys), np.concatenate(ch)


def scipy_fit(reg, scale, exact_jacobian=True, method="dogbox"):
    """tandem_calibrate's two passes on scipy: the channels' noise from a plain
    fit, then whitened with a Huber loss (f_scale 1.345, as Ceres' HuberLoss).
    dogbox with the exact Jacobian is scipy's fastest here (measured: trf takes
    4-5x as long, its lsmr solvers 30-100x); trf with finite differences is
    what least_squares does by default."""
    A, y, ch = design(reg, scale)
    q, sigma = np.ones(11), np.full(3, 0.1)
    for robust in (False, True):
        w = 1 / sigma[ch]
        Aw, yw = A * w[:, None], y * w
        # the tolerances tandem_calibrate gives Ceres
        res = least_squares(lambda x: Aw @ x - yw, q, jac=(lambda x: Aw) if exact_jacobian else "2-point",
                            bounds=(0, np.inf), method=method, loss="huber" if robust else "linear", f_scale=1.345,
                            ftol=1e-9, xtol=1e-9, gtol=1e-10)
        q = res.x
        r = A @ q - y
        sigma = np.array([math.sqrt(np.mean(r[ch == c] ** 2)) for c in range(3)])
    return list(q * scale)


def figures(build, repeats=3):
    with tempfile.TemporaryDirectory(prefix="tandem-bench-cal-") as tmp:
        return measure(build, Path(tmp), repeats)


def measure(build, tmp, repeats):
    log, reg = tmp / "id60.lcm", tmp / "reg.csv"
    subprocess.run([str(build / "hil" / "tandem_hil"), "run", str(paths.SCENARIOS / "identify.scn"),
                    "--bus", "inproc", "--set", "scenario.hold=60", *sets(TRUTH), *sets(NOMINAL), "--log", str(log),
                    "--quiet"], check=True, capture_output=True)
    ceres_fit, ceres_solve, scipy_s, scipy_trf_s, scipy_fd_s, j = [], [], [], [], [], None
    for _ in range(repeats):
        time.sleep(1.0)  # numpy's BLAS threads spin a while after work: let them rest before Ceres' turn
        p = subprocess.run([str(build / "calibration" / "tandem_calibrate"), str(log), "--json", "-", "--quiet",
                            "--method", "ee", "--regressors", str(reg)], capture_output=True, text=True, check=True)
        j = json.loads(p.stdout[p.stdout.index("{"):])
        ceres_fit.append(j["fit_s"]), ceres_solve.append(j["solve_s"])
        data = np.genfromtxt(reg, delimiter=",", names=True)
        scale = [j["parameters"][k]["scale"] for k in KEYS]  # the scales tandem_calibrate fits over
        t0 = time.perf_counter()
        sp = scipy_fit(data, scale)
        scipy_s.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        sp_trf = scipy_fit(data, scale, method="trf")
        scipy_trf_s.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        sp_fd = scipy_fit(data, scale, exact_jacobian=False, method="trf")
        scipy_fd_s.append(time.perf_counter() - t0)
    t = [truth_values()[k] for k in KEYS]
    ceres_v = [j["parameters"][k]["value"] for k in KEYS]
    err = lambda v: max(abs(a / b - 1) for a, b in zip(v, t))  # noqa: E731
    diff = max(abs(a / b - 1) for a, b in zip(sp, ceres_v))
    return {"seconds": 60, "samples": sum(j["samples"]), "cycles": int(len(data)),
            "ceres_fit_s": statistics.median(ceres_fit), "ceres_solve_s": statistics.median(ceres_solve),
            "scipy_s": statistics.median(scipy_s), "scipy_trf_s": statistics.median(scipy_trf_s),
            "scipy_fd_s": statistics.median(scipy_fd_s),
            "ceres_err": err(ceres_v), "scipy_err": err(sp), "scipy_trf_err": err(sp_trf), "scipy_fd_err": err(sp_fd),
            "ceres_vs_scipy": diff}


def table(f):
    return [
        f"| calibration fit, 60 s identify log ({f['cycles']} cycles, {f['samples']} residuals) | Ceres "
        f"(`tandem_calibrate`) | scipy `least_squares` (same residuals) | scipy / Ceres |",
        "|---|---|---|---|",
        f"| solving, both passes (scipy at its fastest: dogbox, the exact Jacobian) | {f['ceres_solve_s']:.3f} s | "
        f"{f['scipy_s']:.3f} s | {f['scipy_s'] / f['ceres_solve_s']:.2f} |",
        f"| solving, both passes (scipy: trf, the exact Jacobian) | | {f['scipy_trf_s']:.3f} s (largest error "
        f"{100 * f['scipy_trf_err']:.2f} %) | {f['scipy_trf_s'] / f['ceres_solve_s']:.2f} |",
        f"| solving, both passes (scipy's default: trf, a finite-difference Jacobian) | | {f['scipy_fd_s']:.3f} s "
        f"(largest error {100 * f['scipy_fd_err']:.2f} %) | {f['scipy_fd_s'] / f['ceres_solve_s']:.2f} |",
        f"| the whole fit (problem built, solved, covariance) | {f['ceres_fit_s']:.3f} s | | |",
        f"| largest error against the truth (11 parameters) | {100 * f['ceres_err']:.2f} % | "
        f"{100 * f['scipy_err']:.2f} % | largest difference {100 * f['ceres_vs_scipy']:.3f} % |",
    ]


def run_measured(cmd):
    """a command's stdout and its peak resident memory (KiB), from its own rusage"""
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    out = p.stdout.read()
    _, status, ru = os.wait4(p.pid, 0)
    p.returncode = os.waitstatus_to_exitcode(status)
    return out, ru.ru_maxrss


def methods(build, holds=(60, 600)):
    """the output-error fit beside the equation-error one on identify logs of
    each length in `holds` (seconds): the whole fit's time, peak memory,
    largest error against the truth, windows"""
    rows = []
    with tempfile.TemporaryDirectory(prefix="tandem-bench-oe-") as tmp:
        for hold in holds:
            log = Path(tmp) / f"id{hold}.lcm"
            subprocess.run([str(build / "hil" / "tandem_hil"), "run", str(paths.SCENARIOS / "identify.scn"),
                            "--bus", "inproc", "--set", f"scenario.hold={hold}", *sets(TRUTH), *sets(NOMINAL),
                            "--log", str(log), "--quiet"], check=True, capture_output=True)
            t = truth_values()
            for method in ("ee", "oe"):
                out, rss = run_measured([str(build / "calibration" / "tandem_calibrate"), str(log), "--json", "-",
                                         "--quiet", "--method", method])
                j = json.loads(out[out.index("{"):])
                e = [abs(j["parameters"][k]["value"] / t[k] - 1) for k in KEYS if j["parameters"][k]["identified"]]
                rows.append({"hold": hold, "method": method, "fit_s": j["fit_s"], "rss_mib": rss / 1024,
                             "err": max(e) if e else float("nan"), "given": len(e),
                             "windows": j.get("output_error", {}).get("windows", 0)})
    return rows


def methods_table(rows):
    out = ["| identify log | fit | whole fit | peak memory | largest error (parameters given) | windows |",
           "|---|---|---|---|---|---|"]
    for r in rows:
        name = "output error" if r["method"] == "oe" else "equation error"
        out.append(f"| {r['hold']} s | {name} | {r['fit_s']:.2f} s | {r['rss_mib']:.0f} MiB | "
                   f"{100 * r['err']:.2f} % ({r['given']}) | {r['windows'] or ''} |")
    return out


if __name__ == "__main__":
    print("\n".join(methods_table(methods(paths.BUILD))))
