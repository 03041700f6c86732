"""Scenario kinds own themselves: a kind is one .cpp and one .scn (a kind
kept outside hil/scenarios runs in a HIL built with its folder, and the HIL
without it does not know it), no kind is named anywhere else in hil/, and
every report's figures are the ones figures.csv gives its kind."""
import json
import re
import subprocess

import numpy as np
import pytest

from conftest import BUILD, HIL, ROOT, SCENARIOS, run_hil
from tandem_tools import figures, lcmlog, paramcsv

EXTRA = BUILD / "tests" / "tandem_hil_extra_kind"
KINDS = ROOT / "tests" / "kinds"
# the kind's scenario file: with its .cpp, the whole of a new kind (written here, so that the tree holds
# no scenario the HIL proper does not know)
SCN = """# A kind from outside hil/scenarios (tests/kinds/hold_still.cpp): hold 1 s.
kind = hold-still
description = hold the payload 1 s, the squeeze 10 % up halfway
scenario.hold = 1
check.creep_m = 1e-4
"""


@pytest.fixture
def scn(tmp_path):
    p = tmp_path / "hold-still.scn"
    p.write_text(SCN)
    return p


def test_a_kind_from_a_folder_of_its_own_runs_its_stages_and_is_judged(tmp_path, scn):
    assert sorted(p.name for p in KINDS.iterdir()) == ["hold_still.cpp"]  # the kind's code, all of it
    rep, log = tmp_path / "r.json", tmp_path / "r.lcm"
    p = subprocess.run([str(EXTRA), "run", str(scn), "--bus", "inproc", "--quiet",
                        "--report", str(rep), "--log", str(log)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr
    r = json.loads(rep.read_text())
    assert r["kind"] == "hold-still" and r["passed"] and set(r["figures"]) == {"payload_creep_m"}
    # its run state's second stage: the squeeze written 10 % up halfway, which the springs then hold
    msgs, _ = lcmlog.read(log)
    tr = lcmlog.table(msgs["TANDEM_TRUTH"])
    f_in = paramcsv.defaults()["ctl.f_in"]
    held = (tr["f1"][-1] - tr["f2"][-1]) / 2  # the default allocation shares the squeeze equally
    assert abs(held - 1.1 * f_in) < 0.03 * f_in, held
    assert any("squeeze 10 % up" in m.text for m in msgs["TANDEM_EVENT"])


def test_the_hil_without_that_folder_does_not_know_the_kind_and_lists_those_it_has(scn):
    p = subprocess.run([str(HIL), "run", str(scn), "--bus", "inproc"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "unknown kind 'hold-still'" in p.stderr, p.stderr
    listed = set(re.search(r"there are: ([^)]*)\)", p.stderr).group(1).split(", "))
    scn_kinds = {re.search(r"^kind = (\S+)", f.read_text(), re.M).group(1) for f in SCENARIOS.glob("*.scn")}
    assert listed == scn_kinds and len(listed) == len(list(SCENARIOS.glob("*.cpp")))


def test_no_kind_is_named_outside_its_own_file():
    names = {re.search(r"^kind = (\S+)", f.read_text(), re.M).group(1) for f in SCENARIOS.glob("*.scn")}
    hil = [f for f in (ROOT / "hil").rglob("*") if f.suffix in (".cpp", ".hpp")]
    assert len(hil) > 30 and len(names) >= 8
    # a kind's name as a string literal: only in its own file (its name()), nowhere else in the HIL
    named = [(f.name, n) for f in hil for n in names if f'"{n}"' in f.read_text()]
    own = {(f.name, n) for f in SCENARIOS.glob("*.cpp") for n in names if f'return "{n}";' in f.read_text()}
    assert len(own) == len(names) and set(named) == own, set(named) - own


@pytest.mark.parametrize("scenario", sorted(p.stem for p in SCENARIOS.glob("*.scn")))
def test_every_report_gives_exactly_the_figures_the_schema_gives_its_kind(tmp_path, scenario):
    r = run_hil(tmp_path, scenario, "--bus", "inproc")
    assert r.rc == 0, r.out
    kind = r.report["kind"]
    want = figures.of_kind(kind)
    assert want and set(r.figures) == set(want), (kind, set(r.figures) ^ set(want))
    for name, v in r.figures.items():
        unit = figures.unit(name)
        if unit == "bool":
            assert isinstance(v, bool), (name, v)
        else:
            assert all(np.isfinite(np.asarray(v, dtype=float)).ravel()), (name, v)


def test_the_schema_names_every_figure_once_with_its_unit_kinds_and_meaning():
    s = figures.schema()
    kinds = {re.search(r"^kind = (\S+)", f.read_text(), re.M).group(1) for f in SCENARIOS.glob("*.scn")}
    assert len(s) >= 40
    for name, f in s.items():
        assert re.fullmatch(r"[a-z][a-z0-9_]*", name) and f["unit"] and f["meaning"], name
        assert set(f["kinds"]) <= kinds, (name, f["kinds"])
    # the judges write figures only through the generated names (a misspelt one does not compile)
    srcs = [p for p in (ROOT / "hil").rglob("*.cpp")]
    assert not [p for p in srcs if re.search(r'figures\(\)\s*\[', p.read_text())]
    used = {m for p in srcs for m in re.findall(r"fig::(\w+)", p.read_text())}
    assert used == set(s), set(s) ^ used
