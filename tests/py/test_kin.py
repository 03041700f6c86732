"""./tandem kin analyze: the chapter-2 analysis on files, and its refusals."""
import copy
import json
import subprocess

import pytest

from conftest import BUILD, ROOT

KIN = BUILD / "theory" / "tandem_kin"
EX = ROOT / "examples" / "kin"


def analyze(path):
    return subprocess.run([str(KIN), "analyze", str(path), "--json", "-"], capture_output=True, text=True, timeout=30)


def test_two_six_dof_arms_with_six_d_springs_have_twelve_dof():
    p = analyze(EX / "two_puma_6d_springs.json")
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    assert r["dof"] == 12 and r["dof_by_count"] == 12  # thesis 2.3.6
    assert r["shared_elastic_dim"] == 6
    assert r["object_mobility"] == 6 and r["moves_in_every_direction"]
    assert len(r["representative_joints"]) == 12


def test_thesis_planar_pair_analysis():
    p = analyze(EX / "thesis_planar.json")
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    assert r["task_dim"] == 3
    # 3 + 3 joints, 3 + 3 equivalent joints, 3 closure equations, 3 balances
    assert r["dof"] == 6
    assert r["object_mobility"] == 3


def test_a_stiff_direction_the_actuators_cannot_bend_is_rigid(tmp_path):
    d = json.loads((EX / "two_puma_6d_springs.json").read_text())
    for a in d["arms"]:
        a["stiffness"][2][2] = 1e9  # z translation: 100 N makes 1e-7 m
    f = tmp_path / "stiff.json"
    f.write_text(json.dumps(d))
    r = json.loads(analyze(f).stdout)
    for name in ("left", "right"):
        assert r["arms"][name]["rigid_dim"] == 1
    assert r["dof"] == 11  # one direction fewer in the union of the elastic spaces


@pytest.mark.parametrize("edit,field", [
    (lambda d: d["arms"][0]["stiffness"][0].__setitem__(1, 5.0), "arms[0].stiffness"),   # not symmetric
    (lambda d: d["arms"][1]["stiffness"][0].__setitem__(0, -1.0), "arms[1].stiffness"),  # indefinite
    (lambda d: d["arms"][0].pop("joints"), "arms[0].joints"),
    (lambda d: d["arms"][0]["effort_limits"].pop(), "arms[0].effort_limits"),
    (lambda d: d["arms"][1]["stiffness"].pop(), "arms[1].stiffness"),
    (lambda d: d.pop("task"), "task"),
    (lambda d: d["arms"].pop(), "arms"),
])
def test_malformed_file_exits_2_naming_the_field(tmp_path, edit, field):
    d = json.loads((EX / "two_puma_6d_springs.json").read_text())
    edit(d)
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(d))
    p = analyze(f)
    assert p.returncode == 2
    assert field in p.stderr, p.stderr


def test_not_json_exits_2(tmp_path):
    f = tmp_path / "x.json"
    f.write_text("{ arms: ")
    assert analyze(f).returncode == 2


def test_a_folder_or_two_arms_with_one_name_are_refused_not_aborted_or_merged(tmp_path):
    p = analyze(tmp_path)
    assert p.returncode == 2 and "is a folder" in p.stderr, (p.returncode, p.stderr)  # it aborted (rc 134)
    d = json.loads((EX / "thesis_planar.json").read_text())
    for a in d["arms"]:
        a["name"] = "same"
    f = tmp_path / "dup.json"
    f.write_text(json.dumps(d))
    p = analyze(f)
    # one name for both: the report, keyed by name, would silently have kept one arm
    assert p.returncode == 2 and "both arms are named 'same'" in p.stderr, p.stderr
