"""The controller step (float, fixed point, the n-arm library) and a lock-step
HIL run's rate (in process, over the hub; bench/hil.py puts them together):
wall-clock figures, and callgrind's instruction counts, which do not depend on
the machine's load."""
import json
import re
import subprocess
import tempfile
from pathlib import Path

from tandem_tools import paths


def step_ns(numeric, n=200000):
    exe = "bench_narm" if numeric == "narm" else f"bench_step_{numeric}"
    out = subprocess.run([str(paths.BUILD / "tests" / exe), str(n)], capture_output=True, text=True,
                         check=True).stdout
    return float(re.search(r"([\d.]+) ns/step", out).group(1))


def callgrind_instr(numeric, n):
    exe = "bench_narm" if numeric == "narm" else f"bench_step_{numeric}"
    with tempfile.TemporaryDirectory() as d:
        outf = Path(d) / "cg.out"
        subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={outf}",
                        str(paths.BUILD / "tests" / exe), str(n)],
                       capture_output=True, text=True, check=True)
        for line in outf.read_text().splitlines():
            if line.startswith("summary:") or line.startswith("totals:"):
                return int(line.split()[1])
    raise RuntimeError("no callgrind summary")


def hil_report(bus, scenario="transport"):
    with tempfile.TemporaryDirectory() as d:
        rep = Path(d) / "r.json"
        subprocess.run([str(paths.HIL), "run", str(paths.SCENARIOS / f"{scenario}.scn"),
                        "--bus", bus, "--quiet", "--report", str(rep)], capture_output=True, text=True, check=True)
        return rep.read_text()


def hil_rate(bus, scenario="transport"):
    r = json.loads(hil_report(bus, scenario))
    return r["cycles"] / r["wall_s"], r["sim_s"] / r["wall_s"]
