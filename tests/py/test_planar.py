"""The thesis's planar simulation (3.7) reproduced: figures against the
designed error system, computed here with numpy from the run's own initial
errors, and against the compliance of Table 3.7 (Fig. 3.30)."""
import json
import subprocess

import numpy as np
import pytest

from conftest import BUILD
from theory import designed_planar, settling_time as settle

PLANAR = BUILD / "theory" / "tandem_planar"
DIRS = ["x", "y", "phi"]
M = np.diag([1.0, 1.0, 1.3e-3])
K = np.diag([1.0e3, 2.0e3, 2.0])


def run(tmp_path, sim):
    rep = tmp_path / f"{sim}.json"
    p = subprocess.run([str(PLANAR), "run", sim, "--report", str(rep), "--csv", str(tmp_path)], capture_output=True,
                       text=True, timeout=300)
    return p, json.loads(rep.read_text())


def csv(tmp_path, name):
    return np.genfromtxt(tmp_path / f"{name}.csv", delimiter=",", names=True)


@pytest.mark.parametrize("sim", ["sim1", "sim3"])
def test_sim1_errors_follow_the_designed_poles_per_direction(tmp_path, sim):
    p, rep = run(tmp_path, sim)
    assert p.returncode == 0, p.stdout + p.stderr
    d = csv(tmp_path, sim)
    n = 400
    des = designed_planar(d, n, M, K, np.diag([4.0e3, 2.0e3, 1.0e3]), np.diag([1.3e2, 90.0, 65.0]))
    for k, c in enumerate(DIRS):
        obj = settle(d[f"e{c}"][:n])
        arm = max(settle(d[f"e1{c}"][:n]), settle(d[f"e2{c}"][:n]))
        obj_exp = settle(des[:, 0, k])
        arm_exp = max(settle(des[:, 1, k]), settle(des[:, 2, k]))
        assert obj == pytest.approx(obj_exp, rel=0.03), c
        assert arm == pytest.approx(arm_exp, rel=0.03), c
        assert rep["directions"][c]["object_settle_s"] == pytest.approx(obj, abs=1.5e-3)
    # Fig. 3.20's initial arm errors, plotted as x_i - x_id: x positive, y and phi negative
    x0 = {c: -d[f"e1{c}"][0] for c in DIRS}
    assert x0["x"] > 0 and x0["y"] < 0 and x0["phi"] < 0
    # arms first: the arm errors have died long before the object's
    assert max(rep["directions"][c]["arm_settle_s"] for c in DIRS) < min(
        rep["directions"][c]["object_settle_s"] for c in DIRS)


def test_sim1_object_poles_are_the_roots_not_the_printed_values():
    # 3.7.3 prints poles "-63, -45, -32": those are sqrt(K_pmd); the roots are these
    for kp, kv, roots in ((4000, 130, (-50, -80)), (2000, 90, (-40, -50)), (1000, 65, (-25, -40))):
        r = sorted(np.roots([1, kv, kp]).real)
        assert r == pytest.approx(sorted(roots))
        assert np.sqrt(kp) != pytest.approx(-min(roots), rel=0.05)


def test_sim2_tracks_within_1e_5_throughout(tmp_path):
    p, rep = run(tmp_path, "sim2")
    assert p.returncode == 0, p.stdout
    d = csv(tmp_path, "sim2")
    for c in DIRS:
        assert np.abs(d[f"e{c}"]).max() < 1e-5, c
        assert rep["directions"][c]["max_tracking_error"] < 1e-5
    # and it did move: 0.1 m, 0.1 m, 0.3 rad (Table 3.6)
    assert d["xm"][-1] - d["xm"][0] == pytest.approx(0.1, abs=1e-5)
    assert d["phim"][-1] - d["phim"][0] == pytest.approx(0.3, abs=1e-5)


def test_sim4_compliance_and_spring_deflections(tmp_path):
    p, rep = run(tmp_path, "sim4")
    assert p.returncode == 0, p.stdout
    kpmd = 500.0  # Table 3.7
    F = {"x": 10.0, "y": 10.0, "phi": 0.1}
    for c, Mk, Kk, d_exp in (("x", 1.0, 1.0e3, 0.005), ("y", 1.0, 2.0e3, 0.0025), ("phi", 1.3e-3, 2.0, 0.025)):
        r = rep["directions"][c]
        assert r["steady_deviation"] == pytest.approx(F[c] / (Mk * kpmd), rel=0.01)
        for dfl in r["spring_deflection"]:
            assert abs(dfl) == pytest.approx(d_exp, rel=0.01)
            assert abs(dfl) == pytest.approx(F[c] / 2 / Kk, rel=0.01)
    assert rep["directions"]["x"]["steady_deviation"] == pytest.approx(0.02, rel=0.01)
    assert rep["directions"]["phi"]["steady_deviation"] == pytest.approx(0.1 / (1.3e-3 * 500), rel=0.01)
    # Fig. 3.30's 0.625 N m/rad reading: I = 1.25e-3 gives the printed 0.16 rad
    assert rep["directions"]["phi"]["expected_deviation_with_1.25e-3"] == pytest.approx(0.16, rel=1e-6)


def test_unknown_simulation_exits_2():
    p = subprocess.run([str(PLANAR), "run", "sim9"], capture_output=True, text=True)
    assert p.returncode == 2 and "sim9" in p.stderr
