"""Fit model.* (springs, axes, rail friction, payload) from a bus recording.

Fit the model.* parameters (springs, axes' masses and rail friction,
payload mass) from a recording of the bus, on Ceres.

LOG is a Tandem LCM log (its TANDEM_CAN channel), a candump -l capture, or a
python-can capture (.log, .asc, .blf: converted to candump text first). The
plant's truth in a log is never read. Record an excitation with
`./tandem hil run identify --log id.lcm` (or the same on a bench).

  calibrate id.lcm --out cal.csv       then: ./tandem hil run vibration --params cal.csv
  calibrate capture.asc --plot plots/ --json cal.json
  calibrate id.lcm --validate id2.lcm --plot plots/   a second identify run checks the model

Exit: 0 every parameter identified, 1 some not identified (named, no value
given), 2 bad input.
"""
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from tandem_tools import cli, exits, paths


def to_candump(path, out):
    """A python-can capture as candump -l text (what tandem_calibrate reads)."""
    import can
    n = 0
    with open(out, "w") as f:
        try:
            for m in can.LogReader(str(path)):
                if m.is_extended_id or m.is_remote_frame or m.is_error_frame:
                    continue
                f.write(f"({m.timestamp:.6f}) can0 {m.arbitration_id:03X}#{bytes(m.data).hex().upper()}\n")
                n += 1
        except Exception as e:  # a corrupt capture: say so, do not crash
            raise ValueError(f"cannot read the capture '{path}': {e}")
    return n


def plot(series_csv, out_dir, result):
    import csv
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    rows = list(csv.DictReader(open(series_csv)))
    t = np.array([float(r["t"]) for r in rows])

    def col(name):
        return np.array([float(r[name]) if r[name] else np.nan for r in rows])
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    chans = [("axis 1: motor force u_1", "u1", "model1"), ("axis 2: motor force u_2", "u2", "model2"),
             ("payload: M x''_m", "payload", "model_payload")]
    # per equation: measured against the model over time, the residual over
    # time (where it departs: a phase the model lacks), and its distribution
    f, ax = plt.subplots(len(chans), 3, figsize=(17, 9), squeeze=False, gridspec_kw={"width_ratios": [3, 2, 1]})
    for r, (title, meas, mod) in enumerate(chans):
        y, m = col(meas), col(mod)
        ax[r][0].plot(t, y, ".", ms=4, alpha=0.35, label="measured")  # wide and light: the model shows on top
        ax[r][0].plot(t, m, ".", ms=0.8, color="C3", label="model (fitted)")
        ax[r][0].set_title(title, fontsize=9)
        ax[r][0].set_ylabel("N")
        ax[r][0].legend(fontsize=7, markerscale=6)
        ax[r][0].set_xlim(t[0], t[-1])  # one time axis for all three (gaps: samples not used)
        e = y - m
        ax[r][1].plot(t, e, ".", ms=1.0, color="C2")
        ax[r][1].set_xlim(t[0], t[-1])
        ax[r][1].set_ylabel("N")
        ax[r][1].set_title("residual (measured - model)", fontsize=9)
        res = e[np.isfinite(e)]
        ax[r][2].hist(res, bins=80, color="C2")
        ax[r][2].set_title(f"residual, rms {np.sqrt(np.mean(res ** 2)) if len(res) else 0:.4f} N", fontsize=9)
        ax[r][2].set_xlabel("N")
    ax[-1][0].set_xlabel("t (s)")
    ax[-1][1].set_xlabel("t (s)")
    f.suptitle(f"calibration of {result.get('log', '')}: measured against the fitted model")
    f.tight_layout()
    f.savefig(out / "calibration.png", dpi=80)
    plt.close(f)
    return out / "calibration.png"


def plot_validation(out_dir, v):
    """per output: the residuals' autocorrelation and their correlation with
    the motor force against the 99 % band of white noise (MATLAB resid's
    picture), the fit % in each title"""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    outs = v.get("outputs", {})
    f, ax = plt.subplots(len(outs), 2, figsize=(13, 2.4 * max(1, len(outs))), squeeze=False)
    for r, (name, c) in enumerate(outs.items()):
        lags = np.arange(1, len(c["autocorr"]) + 1)
        ax[r][0].bar(lags, c["autocorr"], color="C0")
        ax[r][0].set_title(f"{name}: fit {c['fit_percent']:.2f} %, residuals' autocorrelation", fontsize=9)
        xl = np.arange(len(c["xcorr"])) - (len(c["xcorr"]) - 1) // 2
        ax[r][1].bar(xl, c["xcorr"], color="C1")
        ax[r][1].set_title(f"{name}: residuals against the motor force", fontsize=9)
        for k in (0, 1):
            ax[r][k].axhspan(-c["band"], c["band"], color="0.85", zorder=0, label="99 % band of white noise")
            ax[r][k].axhline(0, color="0.3", lw=0.5)
        ax[r][0].legend(fontsize=7, loc="upper right")
    ax[-1][0].set_xlabel("lag (samples, 1 ms)")
    ax[-1][1].set_xlabel("lag (samples, 1 ms; positive: the force leads)")
    f.suptitle(f"validation on {v.get('recording', '')}: the model integrated from the currents, "
               f"{v.get('windows', 0)} windows")
    f.tight_layout()
    path = Path(out_dir) / "validation.png"
    f.savefig(path, dpi=80)
    plt.close(f)
    return path


def run(a):
    log = Path(a.log)
    if not log.exists():
        raise SystemExit(f"calibrate: no file '{log}'")
    if not paths.CALIBRATE.exists():
        raise SystemExit(f"calibrate: {paths.CALIBRATE} is not built (./tandem setup)")
    if a.plot:  # a plot that cannot be written is said before the fit, not after --out is written
        try:
            Path(a.plot).mkdir(parents=True, exist_ok=True)
            if not os.access(a.plot, os.W_OK):
                raise OSError(f"'{a.plot}' is not writable")
        except OSError as e:
            raise SystemExit(f"calibrate: cannot write plots to '{a.plot}': {e}")
    cli.writable(a.json, "--json")
    cli.writable(a.out, "--out")  # said before the fit, not after it
    with tempfile.TemporaryDirectory() as d:
        src = log
        if log.suffix.lower() in (".asc", ".blf"):
            src = Path(d) / "capture.candump"
            try:
                n = to_candump(log, src)
            except ValueError as e:
                raise SystemExit(f"calibrate: {e}")
            if n == 0:
                raise SystemExit(f"calibrate: '{log}' holds no CAN frames python-can can read")
            print(f"calibrate: {log.name}: {n} frames converted to candump text", file=sys.stderr)
        res_json = Path(d) / "r.json"
        cmd = [str(paths.CALIBRATE), str(src), "--json", str(res_json)]
        for opt, v in (("--out", a.out), ("--init", a.init), ("--cutoff", a.cutoff), ("--max-rel-sigma", a.max_rel_sigma),
                       ("--method", a.method), ("--validate", a.validate), ("--threads", a.threads)):
            if v is not None:
                cmd += [opt, str(v)]
        series = Path(d) / "series.csv"
        if a.plot:
            cmd += ["--series", str(series)]
        # a converted capture's messages name the user's file, not the temporary one
        p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE if src != log else None, text=True)
        if p.stderr:
            print(p.stderr.replace(str(src), str(log)), end="", file=sys.stderr)
        if p.returncode == exits.BAD_INPUT or not res_json.exists():
            return p.returncode or exits.BAD_INPUT
        result = json.loads(res_json.read_text())
        if a.json:
            cli.write_json(a.json, result, "calibrate")
        if a.json != "-":
            print(p.stdout, end="")
        if a.plot:
            print(f"calibrate: plot {plot(series, a.plot, result)}", file=sys.stderr)
            if "validation" in result:
                print(f"calibrate: plot {plot_validation(a.plot, result['validation'])}", file=sys.stderr)
        return p.returncode


def add_parser(sub):
    p = cli.add_parser(sub, "calibrate", __doc__)
    p.add_argument("log", help="an LCM log, a candump -l capture or a python-can .log/.asc/.blf")
    p.add_argument("--out", metavar="FILE", help="write the identified model.* values as a parameter file "
                   "(for --params)")
    p.add_argument("--plot", metavar="DIR", help="measured against model per channel, and the residuals (PNG)")
    cli.add_json(p, "the whole result (values, sigmas, correlations, residuals)")
    p.add_argument("--init", metavar="FILE", help="nominal values (a parameter file; its rows win); the rest from "
                   "the log's TANDEM_PARAMS, else params.csv's defaults")
    p.add_argument("--cutoff", type=float, metavar="HZ", help="the low-pass every term goes through (1-200 Hz, "
                   "default 25)")
    p.add_argument("--max-rel-sigma", type=float, metavar="X", help="a parameter whose 1 sigma exceeds X of its "
                   "value (or of the smallest magnitude of it that matters, the larger) is not given "
                   "(1e-6 to 10, default 0.25)")
    p.add_argument("--method", choices=("ee", "oe"), help="ee (the default): equation error on low-passed "
                   "signals; oe: output error, the model integrated from the currents (docs/calibration.md)")
    p.add_argument("--validate", metavar="LOG2", help="check the fitted model on another recording ('-': on this "
                   "one): per output the fit %% and the residuals' whiteness, in the table, the JSON and --plot")
    p.add_argument("--threads", type=int, metavar="N", help="Ceres' threads (default: the machine's cores, at most 4)")
    p.set_defaults(func=run)
