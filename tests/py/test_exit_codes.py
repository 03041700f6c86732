"""The README's exit contract of a HIL run, one test per class: 0 passed,
1 a figure out of tolerance, 2 bad input (named, refused before the run so
nothing is lost), 3 the run broke (test_runs.py kills the firmware), 4 refused
up front. And the verdicts that used to lie: a quantity the scenario's kind
does not use, a refused move, a long hold cut short."""
import json
import subprocess
import time

import pytest

from conftest import BUILD, HIL, SCENARIOS, run_hil


def hil(*args, timeout=120):
    return subprocess.run([str(HIL), "run", *map(str, args)], capture_output=True, text=True, timeout=timeout)


def test_0_a_run_within_its_tolerances_passes(tmp_path):
    r = run_hil(tmp_path, "grasp")
    assert r.rc == 0 and r.report["passed"], r.out


def test_1_a_figure_out_of_tolerance_fails_the_run(tmp_path):
    sc = tmp_path / "tight.scn"
    # the squeeze held within 1 ppm of ctl.f_in: the springs' sensor resolution (1 um, the DBC) alone is
    # 1e-6 m x 1200 N/m = 1.2 mN, 150 ppm of 8 N, so the figure must fail
    text = (SCENARIOS / "grasp.scn").read_text()
    assert "check.internal_force_rel = 0.05" in text
    sc.write_text(text.replace("check.internal_force_rel = 0.05", "check.internal_force_rel = 1e-6"))
    r = run_hil(tmp_path, sc)
    assert r.rc == 1 and not r.report["passed"] and not r.report["refused"], r.out
    assert "FAIL" in r.out and "internal force" in r.out


@pytest.mark.parametrize("args,words", [
    (["--bus", "nonsense"], "unknown --bus 'nonsense'"),
    (["--bus", "hub:127.0.0.1:99999"], "out of range"),
    (["--bus", "hub:nowhere"], "wants hub:HOST:PORT"),
    (["--bus", "hub", "--firmware-dir", "/nonexistent"], "no firmware '/nonexistent/tandem_fw_float'"),
    (["--bus", "inproc", "--firmware-dir", "/nonexistent"], "no firmware '/nonexistent/tandem_fw_float.so'"),
    (["--report", "/dev/full"], "--report: cannot write '/dev/full'"),
    (["--json", "/dev/full"], "--json: cannot write '/dev/full'"),
    (["--log", "/tmp"], "--log: cannot write '/tmp'"),
    (["--cycle-timeout-ms", "abc"], "--cycle-timeout-ms"),
    (["--seed", "1.5"], "--seed"),
    (["--set", "scenario.hold=30"], "kind 'grasp' does not use 'scenario.hold'"),
])
def test_2_bad_input_is_refused_before_the_run_naming_it(args, words):
    t0 = time.monotonic()
    p = hil(SCENARIOS / "grasp.scn", "--quiet", *args)
    assert p.returncode == 2 and words in p.stderr, (args, p.returncode, p.stdout, p.stderr)
    assert "PASSED" not in p.stdout and time.monotonic() - t0 < 10  # refused up front, not after a run


def test_2_a_scenario_file_setting_a_quantity_its_kind_ignores_names_the_line(tmp_path):
    sc = tmp_path / "g.scn"
    sc.write_text((SCENARIOS / "grasp.scn").read_text() + "\nscenario.distance = 0.2\n")
    p = hil(sc, "--quiet")
    n = len(sc.read_text().splitlines())
    assert p.returncode == 2 and f"g.scn:{n}: kind 'grasp' does not use 'scenario.distance'" in p.stderr, p.stderr


def test_2_a_hub_port_out_of_range_is_refused_not_wrapped():
    p = subprocess.run([str(BUILD / "host" / "tandem_hub"), "--port", "99999"], capture_output=True, text=True,
                       timeout=10)
    assert p.returncode == 2 and "0-65535" in p.stderr, p.stderr


def test_4_a_move_the_controller_refuses_fails_the_run_as_refused(tmp_path):
    # 0.1 m in 50 ms: far beyond what the springs and currents allow; before, this run "PASSED" at rest
    r = run_hil(tmp_path, "transport", "--set", "scenario.duration=0.05", "--set", "scenario.transition=0.01")
    assert r.rc == 4 and not r.report["passed"] and r.report["refused"], r.out
    assert "REFUSED" in r.out and "MOVE 0.1" in r.out


def test_a_long_hold_runs_its_whole_length(tmp_path):
    # step-force holds scenario.hold after its push: 25 s is 25 000 cycles, none cut (there was a cap at 20 000)
    r = run_hil(tmp_path, "step-force", "--set", "scenario.hold=25", "--bus", "inproc")
    assert r.rc == 0, r.out
    assert 25000 < r.report["cycles"] < 25000 + 3000  # the hold, after a grasp of well under 3 s


def test_json_dash_puts_the_report_alone_on_stdout_and_the_text_on_stderr():
    p = hil(SCENARIOS / "grasp.scn", "--bus", "inproc", "--json", "-")
    r = json.loads(p.stdout)  # nothing else on stdout
    assert p.returncode == 0 and r["passed"] and r["kind"] == "grasp"
    assert "grasp: PASSED" in p.stderr and "payload creep" in p.stderr
