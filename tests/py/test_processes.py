"""Everything a HIL run starts ends with it, however it ends: killed (SIGKILL:
nothing of the HIL runs, the firmware's parent-death signal ends it),
terminated or interrupted (SIGTERM, SIGINT: the run stops, its report and log
are written and say so, exit 3). No parameter file is left anywhere: the
firmware's parameters travel in a memory file. Before, the firmware of a
killed run on an external hub ran on (its parent then 1) and held the
caller's stdout open."""
import json
import os
import signal
import subprocess
import time

import pytest

from conftest import HIL, SCENARIOS


def children(pid):
    return [int(p) for p in subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout.split()]


def alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie is dead: only its parent's wait is missing
    with open(f"/proc/{pid}/stat") as f:
        return f.read().split(")")[-1].split()[0] != "Z"


def start(tmp_path, hub, *args):
    env = dict(os.environ, TMPDIR=str(tmp_path))  # any temporary file would land here
    p = subprocess.Popen([str(HIL), "run", str(SCENARIOS / "step-force.scn"), "--bus", f"hub:127.0.0.1:{hub}",
                          "--set", "scenario.hold=30", *args], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                         env=env)
    for _ in range(200):  # the firmware is up once the run's events start coming
        fw = children(p.pid)
        if fw:
            break
        time.sleep(0.02)
    assert fw, "no firmware process"
    time.sleep(0.5)
    return p, fw[0]


def test_a_killed_run_leaves_no_firmware_running_and_releases_the_callers_output(tmp_path, hub):
    p, fw = start(tmp_path, hub)
    p.kill()
    t0 = time.monotonic()
    p.stdout.read()  # EOF only once every holder of the pipe (the firmware too) is gone: within 5 s
    assert time.monotonic() - t0 < 5 and p.wait(timeout=5) == -signal.SIGKILL
    for _ in range(100):
        if not alive(fw):
            break
        time.sleep(0.05)
    assert not alive(fw), "the firmware outlived its killed HIL"
    assert list(tmp_path.iterdir()) == [], list(tmp_path.iterdir())  # no parameter file left behind


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_terminated_run_stops_writes_its_report_saying_so_and_ends_its_firmware(tmp_path, hub, sig):
    rep = tmp_path / "r.json"
    p, fw = start(tmp_path, hub, "--report", str(rep))
    p.send_signal(sig)
    out = p.communicate(timeout=20)[0].decode()
    assert p.returncode == 3, out
    r = json.loads(rep.read_text())
    assert not r["passed"] and r["cycles"] < 30000
    assert f"interrupted by {signal.Signals(sig).name}" in out
    assert not alive(fw)
    assert sorted(x.name for x in tmp_path.iterdir()) == ["r.json"]
