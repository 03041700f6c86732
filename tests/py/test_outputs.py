"""Nothing lost silently: every output of a run or a tool on a disk that
fills (a 64 KiB tmpfs; a HIL log of a transport run is about 2 MB) is found
short, said with its path, and ends in a non-zero exit; a cut picture is not
left behind. The disk is real (tmpfs, mounted here as root); where this
machine cannot mount one the tests say so and skip."""
import json
import subprocess
import sys

import pytest

from conftest import BUILD, HIL, ROOT, SCENARIOS

KIN = BUILD / "theory" / "tandem_kin"
PLANAR = BUILD / "theory" / "tandem_planar"
TOOLS = [sys.executable, "-m", "tandem_tools"]


@pytest.fixture
def tiny(tmp_path):
    d = tmp_path / "tiny"
    d.mkdir()
    m = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(d)], capture_output=True, text=True)
    if m.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here ({m.stderr.strip() or m.returncode}): needs root")
    yield d
    subprocess.run(["umount", "-l", str(d)], capture_output=True)


def fill(d):
    """the tmpfs full: what is written there now fails"""
    with open(d / "filler", "wb", buffering=0) as f:
        try:
            while f.write(b"\0" * 4096):
                pass
        except OSError:
            pass


def run(cmd, **kw):
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=300, **kw)


def test_a_log_cut_by_a_full_disk_fails_the_run_naming_the_file_and_where_it_ends(tiny):
    p = run([HIL, "run", SCENARIOS / "transport.scn", "--bus", "inproc", "--quiet", "--log", tiny / "x.lcm"])
    assert p.returncode == 3, p.stdout + p.stderr
    assert f"the log '{tiny / 'x.lcm'}' is cut short" in p.stdout and "No space left on device" in p.stdout
    assert "transport: FAILED" in p.stdout
    # and a report on the same disk says both
    (tiny / "x.lcm").unlink()
    p = run([HIL, "run", SCENARIOS / "transport.scn", "--bus", "inproc", "--quiet", "--log", tiny / "x.lcm",
             "--json", tiny / "r.json"])
    assert p.returncode == 3 and "cannot write the report" in p.stderr and "cut short" in p.stderr, p.stderr


def test_a_picture_that_cannot_be_written_fails_a_passing_run_and_leaves_no_empty_file(tiny):
    p = run([*TOOLS, "hil", "run", "grasp", "--bus", "inproc", "--quiet", "--plot", tiny / "plot"])
    assert p.returncode != 0, p.stdout + p.stderr
    assert "No space left on device" in p.stdout + p.stderr
    assert not (tiny / "plot" / "grasp.png").exists()


def test_every_json_output_on_a_full_disk_is_a_non_zero_exit_naming_its_path(tiny, tmp_path):
    log, rep = tmp_path / "g.lcm", tmp_path / "g.json"
    assert run([HIL, "run", SCENARIOS / "grasp.scn", "--bus", "inproc", "--quiet", "--log", log]).returncode == 0
    kin = sorted((ROOT / "examples" / "kin").glob("*.json"))[0]
    fill(tiny)
    cases = [
        [HIL, "run", SCENARIOS / "grasp.scn", "--bus", "inproc", "--quiet", "--json", tiny / "r.json"],
        [HIL, "replay", log, "--numeric", "fixed", "--json", tiny / "rp.json"],
        [PLANAR, "run", "sim1", "--json", tiny / "p.json"],
        [KIN, "analyze", kin, "--json", tiny / "k.json"],
        [*TOOLS, "log", "info", log, "--json", tiny / "i.json"],
        [*TOOLS, "log", "csv", log, "TANDEM_TRUTH", "-o", tiny / "t.csv"],
        [*TOOLS, "log", "mcap", log, "-o", tiny / "m.mcap"],
    ]
    for cmd in cases:
        p = run(cmd)
        out = cmd[cmd.index("--json") + 1 if "--json" in cmd else -1]
        assert p.returncode in (2, 3), (cmd, p.returncode, p.stdout, p.stderr)
        assert str(out) in p.stderr, (cmd, p.stderr)


def test_text_redirected_onto_a_full_disk_is_a_non_zero_exit(tiny, tmp_path):
    kin = sorted((ROOT / "examples" / "kin").glob("*.json"))[0]
    fill(tiny)
    for cmd in ([KIN, "analyze", kin], [PLANAR, "run", "sim1"], [*TOOLS, "kin", "analyze", kin],
                [*TOOLS, "log", "params", tmp_path / "none.lcm"]):
        with open(tiny / "out.txt", "w") as out:
            p = subprocess.run([str(c) for c in cmd], stdout=out, stderr=subprocess.PIPE, text=True, timeout=300)
        if "none.lcm" in str(cmd[-1]):
            assert p.returncode == 2  # (bad input first)
            continue
        assert p.returncode == 3 and "did not all reach stdout" in p.stderr, (cmd, p.returncode, p.stderr)
