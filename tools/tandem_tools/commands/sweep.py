"""Many runs on Dask over parameter sets, seeds, builds: one table.

Many runs on Dask, one table: every scenario run a sweep spec names
(parameter sets, seeds, numeric builds).

On a local cluster of N worker processes by default (N = the cores), or a
running scheduler (`dask scheduler`, with `dask worker ADDRESS` on the
machines that share this checkout). Prints a progress line, then the summary
per scenario: passed, refused up front (with the reasons), failed (with the
figure). The spec format is in tools/tandem_tools/sweep.py and the README.
Exit 0 when no run failed or broke (refusals are answers, not failures), 1
otherwise, 2 for a bad spec.
"""
import os
import sys
from pathlib import Path

from tandem_tools import cli, exits, figures, sweep


def progress(done, total, elapsed):
    rate = done / elapsed if elapsed > 0 else 0
    eta = (total - done) / rate if rate > 0 else 0
    bar = "#" * int(30 * done / total)
    end = "\n" if done == total else ""
    if sys.stderr.isatty():
        print(f"\r  [{bar:<30}] {done}/{total} runs, {rate:.1f} runs/s, {eta:.0f} s left", end=end,
              file=sys.stderr, flush=True)
    elif done == total or done % max(1, total // 10) == 0:
        print(f"  {done}/{total} runs, {rate:.1f} runs/s, {eta:.0f} s left", file=sys.stderr, flush=True)


def col(name):
    """a table's column of a report figure (a name of figures.csv)"""
    return "fig." + figures.name(name)


def ratio(a, b):
    a, b = col(a), col(b)
    return lambda r: r[a] / r[b]


def scaled(a, k):
    a = col(a)
    return lambda r: abs(r[a]) * k


# each scenario's headline figure: (label, the value from a row)
HEADLINE = {
    "vibration": ("payload settling / designed", ratio("payload_settle_s", "expected_payload_settle_s")),
    "transport": ("max tracking error (um)", scaled("max_tracking_error_m", 1e6)),
    "disturbed-transport": ("max tracking error (um)", scaled("max_tracking_error_m", 1e6)),
    "step-force": ("steady deviation / F/(M K_pmd)", ratio("steady_deviation_m", "expected_deviation_m")),
    "insert": ("contact force / set compliance's", ratio("contact_force_n", "expected_contact_force_n")),
    "grasp": ("payload creep (um)", scaled("payload_creep_m", 1e6)),
    "drop": ("detection delay (ms)", scaled("detection_delay_s", 1e3)),
}


def plot(rows, out):
    """Per scenario, its headline figure over each drawn parameter (a grid of
    panels); refused runs are marked along the bottom, failed ones in red."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    params = sorted({k for r in rows for k in r if k.startswith("param.")})
    if not params:
        return
    colors = {"passed": "tab:green", "failed": "tab:red"}
    cols = min(4, len(params))
    nrows = -(-len(params) // cols)
    for scn in sorted({r["scenario"] for r in rows}):
        rs = [r for r in rows if r["scenario"] == scn]
        label, value = HEADLINE.get(scn, ("outcome", lambda r: 1.0))

        def val(r):
            try:
                return value(r)
            except (KeyError, TypeError, ZeroDivisionError):
                return None
        f, axes = plt.subplots(nrows, cols, figsize=(4 * cols, 3 * nrows), squeeze=False)
        for ax, p in zip(axes.flat, params):
            for outcome, col in colors.items():
                pts = [(r[p], val(r)) for r in rs if r["outcome"] == outcome and p in r and val(r) is not None]
                if pts:
                    ax.scatter(*zip(*pts), s=14, c=col, label=outcome)
            ref = [r[p] for r in rs if r["outcome"] == "refused" and p in r]
            if ref:
                ax.plot(ref, [0] * len(ref), "|", color="tab:orange", label="refused", transform=ax.get_xaxis_transform())
            ax.set_xlabel(p[6:])
            ax.set_ylabel(label, fontsize=8)
            ax.grid(alpha=0.3)
        for ax in list(axes.flat)[len(params):]:
            ax.axis("off")
        axes[0][0].legend(fontsize=7)
        n = {o: sum(r["outcome"] == o for r in rs) for o in ("passed", "refused", "failed")}
        f.suptitle(f"{scn}: {label} over the parameters ({n['passed']} passed, {n['refused']} refused, "
                   f"{n['failed']} failed)")
        f.tight_layout()
        f.savefig(out / f"{scn}.png", dpi=70)
        plt.close(f)


def run(a):
    try:
        spec = sweep.load_spec(a.spec)
    except sweep.SpecError as e:
        raise SystemExit(f"sweep: {e}")
    if not sweep.HIL.exists():
        raise SystemExit(f"sweep: {sweep.HIL} is not built (./tandem setup)")
    if not a.out.endswith((".csv", ".parquet")):
        raise SystemExit("sweep: --out must end in .csv or .parquet")
    if a.workers < 0:
        raise SystemExit(f"sweep: --workers takes 0 (the cores) or more, not {a.workers}")
    cli.writable(a.out, "--out")
    cli.writable(a.json, "--json")
    if a.plot:
        try:
            Path(a.plot).mkdir(parents=True, exist_ok=True)
            probe = Path(a.plot) / ".sweep-probe"
            probe.write_bytes(b"")
            probe.unlink()
        except OSError as e:
            raise SystemExit(f"sweep: cannot write plots into '{a.plot}' ({e.strerror})")
    n = len(sweep.runs(spec))
    where = a.scheduler or f"a local cluster of {a.workers or 'all the'} cores"
    print(f"sweep: {n} runs on {where}", file=sys.stderr)
    try:
        rows = sweep.run_spec(spec, a.scheduler, a.workers, progress)
    except OSError as e:
        raise SystemExit(f"sweep: cannot reach the scheduler {a.scheduler}: {e}")
    except sweep.SpecError as e:
        raise SystemExit(f"sweep: {e}")
    try:
        sweep.write_table(rows, a.out)
    except OSError as e:
        # the runs are done: their table is not lost with the disk
        import tempfile
        fd, keep = tempfile.mkstemp(prefix="sweep-", suffix=Path(a.out).suffix)
        os.close(fd)
        try:
            sweep.write_table(rows, keep)
        except OSError:
            keep = None
        raise SystemExit(f"sweep: cannot write the table to '{a.out}' ({e.strerror})" +
                         (f"; it is in {keep}" if keep else "; nor to the temporary folder: it is lost"))
    s = sweep.summary(rows)
    out = cli.text_out(a.json)
    if a.json:
        cli.write_json(a.json, s, "sweep")
    print(sweep.summary_text(s), file=out)
    print(f"table: {a.out}", file=out)
    if a.plot:
        try:
            plot(rows, a.plot)
        except OSError as e:
            raise SystemExit(f"sweep: cannot write the plots to '{a.plot}' ({e.strerror}); the table is in {a.out}")
        print(f"plots: {a.plot}/", file=out)
    bad = sum(c["failed"] + c["other"] for c in s.values())
    return exits.FAILED if bad else exits.OK


def add_parser(sub):
    p = cli.add_parser(sub, "sweep", __doc__)
    p.add_argument("spec", metavar="SPEC", help="a sweep spec (TOML; examples/sweep/)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="address of a running Dask scheduler (tcp://HOST:PORT)")
    p.add_argument("--workers", type=int, default=0, help="local cluster size (default: the cores)")
    p.add_argument("--out", default="sweep.csv", metavar="FILE", help="the table: .csv or .parquet "
                   "(default sweep.csv)")
    p.add_argument("--plot", metavar="DIR", help="PNGs of the figures over the parameters, one per scenario")
    cli.add_json(p, "the summary per scenario")
    p.set_defaults(func=run)
