"""The cost of each cooperative law (ctl.law) for BENCHMARKS.md: its
instructions per control cycle in the fixed-point build on the emulated
Cortex-M4 (QEMU -icount, target-replay) over a `transport` run of
that law, and the model values it needs from calibration. Instruction counts
do not depend on the machine's load; the laws run one after another in one
call (tandem_tools.compare).
"""
import tempfile

from tandem_tools import compare


def figures():
    with tempfile.TemporaryDirectory() as d:
        res = compare.compare(["transport"], compare.LAW_NAMES, jobs=2, with_cost=True, workdir=d)
    return {"cost": res["cost"], "outcome": {r["law"]: r["outcome"] for r in res["rows"]}}


def table(fig):
    ref = (fig["cost"].get("elastic") or {}).get("step_mean_instr")
    lines = ["| law (`ctl.law`), `transport`, fixed point on the Cortex-M4 | instructions per cycle, mean | largest | "
             "mean / elastic | model values from calibration |", "|---|---|---|---|---|"]
    for name, _, _, needs in compare.LAWS:
        c = fig["cost"].get(name)
        if not c or not c.get("step_mean_instr"):
            lines.append(f"| {name} | {fig['outcome'].get(name, '-')} (no run to count) | | | {len(needs)} |")
            continue
        ratio = f"{c['step_mean_instr'] / ref:.2f}" if ref else "-"
        lines.append(f"| {name} | {c['step_mean_instr']:.0f} | {c['step_max_instr']:.0f} ({c['step_max_us']:.1f} us) | "
                     f"{ratio} | {len(needs)}: {', '.join(needs)} |")
    return lines


if __name__ == "__main__":
    print("\n".join(table(figures())))
