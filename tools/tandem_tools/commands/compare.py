"""Every cooperative law side by side on one testbed (Table 3.1 measured).

Table 3.1 of the thesis measured: every cooperative law side by side on one
testbed, one bus, one firmware, the same seeds.

Every cooperative law (ctl.law: elastic, rigid, virtual-target,
leader-follower, leader-follower-kim, leader-follower-traj; docs/laws.md)
runs each scenario (default: transport, disturbed-transport, step-force,
insert) in the fixed-point build. One table per scenario: tracking error
(max, RMS, against the target the HIL commanded), the internal force's
deviation from the set squeeze (max, RMS; (F_1 - F_2)/2 from the plant's
truth after the scenario acts), residual vibration, settling, compliance
against the designed value, contact force, peak current, the lowest pad
force, and what became of the run (passed the thesis's tolerances, failed
them, refused up front, lost the grasp). Then the cost of each law: the model
values it needs from calibration and its instructions per control cycle on
the emulated Cortex-M4 (from its first scenario's run; --no-cost skips this,
about 15 s per law). --set applies to every run (another testbed, other
gains). Exit 0 when every run ran (whatever its verdict), 2 for bad input,
3 when a run broke.
"""
import sys
from pathlib import Path

from tandem_tools import cli, compare, exits, figures

# (row key, header, scale, format); a column shows only where some row has it. The report's figures by
# their schema names (figures.csv); the rest compare measures on the log (tandem_tools.compare)
F = figures.name
COLUMNS = [
    (F("max_tracking_error_m"), "max err um", 1e6, "{:.1f}"),
    (F("rms_tracking_error_m"), "rms err um", 1e6, "{:.1f}"),
    ("internal_force_max_dev_n", "Fin dev max N", 1, "{:.3f}"),
    ("internal_force_rms_dev_n", "Fin dev rms N", 1, "{:.3f}"),
    (F("residual_vibration_m"), "resid vib um", 1e6, "{:.1f}"),
    (F("payload_settle_s"), "settle s", 1, "{:.3f}"),
    ("compliance_ratio", "compliance x", 1, "{:.2f}"),
    ("contact_ratio", "contact x", 1, "{:.2f}"),
    ("peak_current_a", "peak A", 1, "{:.2f}"),
    ("min_pad_force_n", "min pad N", 1, "{:.2f}"),
]
# Table 3.1 of the thesis: accuracy during motion, internal-force variation, ease of implementation
THESIS = {"virtual-target": ("x", "x", "o"), "leader-follower": ("^", "^", "^"), "elastic": ("o", "o", "x")}


def derived(row):
    if row.get(F("expected_deviation_m")):
        row["compliance_ratio"] = row[F("steady_deviation_m")] / row[F("expected_deviation_m")]
    if row.get(F("expected_contact_force_n")):
        row["contact_ratio"] = row[F("contact_force_n")] / row[F("expected_contact_force_n")]
    return row


def table(rows, scenario):
    rs = [r for r in rows if r["scenario"] == scenario]
    cols = [c for c in COLUMNS if any(c[0] in r for r in rs)]
    head = ["law".ljust(21), "outcome".ljust(10)] + [c[1].rjust(13) for c in cols]
    lines = [f"{scenario}:", "  " + " ".join(head)]
    for r in rs:
        cells = [r["law"].ljust(21), r["outcome"].ljust(10)]
        for k, _, scale, fmt in cols:
            cells.append((fmt.format(r[k] * scale) if k in r else "-").rjust(13))
        lines.append("  " + " ".join(cells))
        if r["outcome"] in ("refused", "lost grasp", "broke") and r.get("reason"):
            lines.append(f"      {r['reason']}")
    return "\n".join(lines)


def cost_table(res):
    lines = ["cost of each law (fixed build):",
             "  " + "law".ljust(21) + " model values from calibration".ljust(34) + "instr/cycle mean".rjust(17)
             + "max".rjust(8) + "max us".rjust(8) + "  thesis Table 3.1 (accuracy, internal force, ease)"]
    for name, _, _, needs in compare.LAWS:
        if name not in res["cost"] and name not in {r["law"] for r in res["rows"]}:
            continue
        c = res["cost"].get(name) or {}
        mean = f"{c['step_mean_instr']:.0f}" if c.get("step_mean_instr") else "-"
        mx = f"{c['step_max_instr']:.0f}" if c.get("step_max_instr") else "-"
        us = f"{c['step_max_us']:.1f}" if c.get("step_max_us") else "-"
        marks = " ".join(THESIS.get(name, ("", "", "")))
        lines.append("  " + name.ljust(21) + f" {len(needs)}: {','.join(needs)}".ljust(34) + mean.rjust(17)
                     + mx.rjust(8) + us.rjust(8) + "  " + marks)
    return "\n".join(lines)


def plot(res, out_dir):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from tandem_tools import lcmlog
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for scenario in dict.fromkeys(r["scenario"] for r in res["rows"]):
        fig, ax = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
        for r in res["rows"]:
            if r["scenario"] != scenario or r["rc"] not in (0, 1):
                continue
            msgs, _ = lcmlog.read(r["log"])
            tr, ctl = lcmlog.table(msgs.get("TANDEM_TRUTH", [])), lcmlog.table(msgs.get("TANDEM_CTL", []))
            if not tr or not ctl or "action_s" not in r:
                continue
            n = min(len(tr["utime"]), len(ctl["utime"]))
            t = tr["utime"][:n] * 1e-6 - r["action_s"]
            w = t >= -0.1
            ax[0].plot(t[w], (tr["x_m"][:n] - ctl["x_md"][:n])[w] * 1e6, label=r["law"])
            ax[1].plot(t[w], ((tr["f1"] - tr["f2"]) / 2)[:n][w], label=r["law"])
        ax[0].set_ylabel("payload error x_m - x_md [um]")
        ax[1].set_ylabel("internal force (F1 - F2)/2 [N]")
        ax[1].set_xlabel("time since the scenario acts [s]")
        for a in ax:
            a.grid(alpha=0.3)
            a.legend(fontsize=8, ncol=3)
        fig.suptitle(f"{scenario}: every law on one testbed (plant truth)")
        fig.tight_layout()
        p = out / f"{scenario}-laws.png"
        fig.savefig(p, dpi=90)
        plt.close(fig)
        written.append(str(p))
    return written


def run(a):
    laws = [l.strip() for l in a.laws.split(",") if l.strip()]
    bad = [l for l in laws if l not in compare.LAW_NAMES]
    if bad or not laws:
        raise SystemExit(f"compare: unknown law {', '.join(bad) or '(none given)'}; the laws: "
                         f"{', '.join(compare.LAW_NAMES)}")
    for s in a.scenarios:
        if not (compare.SCENARIOS / f"{s}.scn").exists():
            raise SystemExit(f"compare: no scenario '{s}' in hil/scenarios")
    for s in a.set:
        if "=" not in s or s.startswith("ctl.law="):
            raise SystemExit(f"compare: --set {s}: needs KEY=VALUE, and the law is what compare varies")
    if a.jobs < 1:
        raise SystemExit(f"compare: --jobs takes 1 or more, not {a.jobs}")
    for what, path in (("--plot", a.plot), ("--keep", a.keep)):
        if path:
            try:
                Path(path).mkdir(parents=True, exist_ok=True)
            except OSError as e:
                raise SystemExit(f"compare: {what} {path}: cannot make that folder ({e.strerror})")
    cli.writable(a.json, "--json")
    out = cli.text_out(a.json)

    def progress(n, total, row):
        print(f"  [{n}/{total}] {row['scenario']} {row['law']}: {row['outcome']}", file=sys.stderr, flush=True)

    print(f"compare: {len(a.scenarios)} scenarios x {len(laws)} laws, fixed-point build", file=sys.stderr)
    res = compare.compare(a.scenarios, laws, a.set, jobs=a.jobs, with_cost=not a.no_cost, workdir=a.keep,
                          progress=progress)
    bad_input = [r for r in res["rows"] if r["rc"] == exits.BAD_INPUT]
    if bad_input:
        raise SystemExit(f"compare: {bad_input[0]['reason']}")
    for r in res["rows"]:
        derived(r)
    for s in a.scenarios:
        print(table(res["rows"], s), file=out)
        print(file=out)
    if not a.no_cost:
        print(cost_table(res), file=out)
    print(f"tuning: {res['tuning']}", file=out)
    if a.plot:
        for p in plot(res, a.plot):
            print(f"plot: {p}", file=out)
    if a.json:
        cli.write_json(a.json, res, "compare")
    return exits.BROKE if any(r["rc"] == exits.BROKE for r in res["rows"]) else exits.OK


def add_parser(sub):
    p = cli.add_parser(sub, "compare", __doc__)
    p.add_argument("scenarios", nargs="*", default=compare.SCENARIO_SET, metavar="SCENARIO",
                   help=f"(default: {' '.join(compare.SCENARIO_SET)})")
    p.add_argument("--laws", default=",".join(compare.LAW_NAMES), help="comma-separated (default: all six)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="for every run")
    p.add_argument("--jobs", type=int, default=2, help="runs at once (default 2)")
    p.add_argument("--no-cost", action="store_true", help="skip the Cortex-M4 instruction counts")
    p.add_argument("--plot", metavar="DIR", help="per scenario, every law's payload error and internal force")
    cli.add_json(p, "every run's figures and each law's cost")
    p.add_argument("--keep", metavar="DIR", help="keep the runs' logs and reports here")
    p.set_defaults(func=run)
