"""Shared helpers: run the HIL and read its report and log."""
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BUILD = Path(os.environ.get("TANDEM_BUILD", ROOT / "build"))

# the bus key every test's controller, HIL and tool share (docs/protocol.md "Authenticated host traffic"): one
# for the test build, never the user's own; made here so that tests which start no HIL find it too
KEY = BUILD / "test-bus.key"
# (written whole under another name, then linked into place: pytest-xdist's workers start at once, and none
# may read a key half written)
KEY.parent.mkdir(parents=True, exist_ok=True)
_tmp = KEY.with_name(f"{KEY.name}.{os.getpid()}")
_fd = os.open(_tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
os.write(_fd, (os.urandom(16).hex() + "\n").encode())
os.close(_fd)
try:
    os.link(_tmp, KEY)
except FileExistsError:
    pass
os.unlink(_tmp)
os.environ["TANDEM_KEY"] = str(KEY)

HIL = BUILD / "hil" / "tandem_hil"
SCENARIOS = ROOT / "hil" / "scenarios"

# the files that wait longest on an emulated guest, first: two workers take a file each in the order
# collected (./tandem test: pytest-xdist --dist loadfile), and the VM suite bounds the phase (its g474 image
# built, then 12 minutes of its TCG guest: 994 s of pytest's 994 s in a CI run of 2026-12-25), so it starts
# at once and the rest goes by beside it
FIRST = ("test_vcan.py", "test_flash_silicon.py")


def pytest_collection_modifyitems(session, config, items):
    items.sort(key=lambda item: FIRST.index(item.path.name) if item.path.name in FIRST else len(FIRST))

# A board has a CPU of its own; here a bench's controller and hub share two cores with the test's tools (each
# `ctl` a Python start-up), and ten cycles in a row without a command disable the drives (plant.cmd_timeout):
# a bench's real-time parts get the real-time class where it is permitted (tandem_hil plant asks for it
# itself), as a rig's host would give them.
FIFO = ["chrt", "-f", "30"] if subprocess.run(["chrt", "-f", "30", "true"], capture_output=True).returncode == 0 \
    else []


def ctl(url, *args, timeout=60):
    """./tandem ctl --bus URL ARGS..."""
    return subprocess.run([sys.executable, "-m", "tandem_tools", "ctl", "--bus", url, *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, cwd=ROOT)


class Run:
    def __init__(self, proc, report, log):
        self.proc, self.report, self.log = proc, report, log
        self.rc = proc.returncode
        self.out = proc.stdout + proc.stderr

    @property
    def figures(self):
        return self.report["figures"]


def build_target(board, *args):
    """./tandem build --target BOARD [ARGS]: the image for a board (its build holds a lock, so that workers
    asking for the same one wait for each other); fails the test where it does not build"""
    p = subprocess.run([str(ROOT / "tandem"), "build", "--target", board, *args], capture_output=True, text=True,
                       timeout=900)
    assert p.returncode == 0, p.stdout + p.stderr
    return p


def run_hil(tmp_path, scenario, *args, name="run", timeout=300):
    report = tmp_path / f"{name}.json"
    log = tmp_path / f"{name}.lcm"
    sc = scenario if os.path.exists(str(scenario)) else SCENARIOS / f"{scenario}.scn"
    cmd = [str(HIL), "run", str(sc), "--report", str(report), "--log", str(log), "--quiet", *map(str, args)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    rep = json.loads(report.read_text()) if report.exists() else None
    return Run(proc, rep, log)


@pytest.fixture
def hub():
    """A standalone hub process on a free loopback port; yields the port."""
    p = subprocess.Popen([str(BUILD / "host" / "tandem_hub"), "--port", "0"], stdout=subprocess.PIPE, text=True)
    line = p.stdout.readline()
    port = int(re.search(r":(\d+)$", line.strip()).group(1))
    yield port
    p.terminate()
    p.wait(timeout=10)


@pytest.fixture
def hil(tmp_path):
    def _run(scenario, *args, name="run", timeout=300):
        return run_hil(tmp_path, scenario, *args, name=name, timeout=timeout)
    return _run
