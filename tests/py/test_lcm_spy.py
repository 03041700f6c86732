"""lcm-spy decodes Tandem's channels: the Java types built from lcmtypes/*.lcm
and found by lcm-spy's own type database (lcm.spy.LCMTypeDatabase, searching
the class path as lcm-spy does), every event of a transport log decoded
through it headless (tools/java/TandemSpyDecode.java). Skipped, with the
reason, where no JDK is or can be installed."""
import os
import re
import subprocess
import sys

import lcm
import pytest

from tandem_tools.bench.log import plain_eventlog
from conftest import ROOT, run_hil
from tandem_tools import lcmjava

TOOL = [sys.executable, "-m", "tandem_tools", "log"]
N_TYPES = len(list((ROOT / "lcmtypes").glob("*.lcm")))


@pytest.fixture(scope="module")
def jdk():
    why = lcmjava.ensure_jdk()
    if why:
        pytest.skip(why)
    lcmjava.build()


def spy_table(out):
    """{channel: (events, decoded, type)} from ./tandem log spy LOG's table"""
    rows = {}
    for line in out.splitlines()[1:]:
        w = line.split()
        rows[w[0]] = (int(w[1]), int(w[2]), w[3] if len(w) > 3 else None)
    return rows


def test_lcm_spy_finds_every_project_type_and_decodes_every_event_of_a_transport_log(jdk, tmp_path):
    r = run_hil(tmp_path, "transport")
    assert r.rc == 0, r.out
    rc, out, err = lcmjava.decode_log(r.log)
    assert rc == 0, err[-2000:]
    # lcm-spy's database finds the project's types (before: 0 of them) ...
    assert int(re.search(r"Found (\d+) LCM types", err).group(1)) >= N_TYPES
    # ... and every event of every channel decodes, as many as LCM's own reader counts
    p = subprocess.run([*TOOL, "spy", str(r.log)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    rows = spy_table(p.stdout)
    counts = plain_eventlog(r.log)
    assert {ch: rows[ch][:2] for ch in counts} == {ch: (n, n) for ch, n in counts.items()}
    assert rows["total"][:2] == (sum(counts.values()),) * 2
    assert rows["TANDEM_TRUTH"][2] == "tandem.truth_t" and rows["TANDEM_CAN"][2] == "tandem.can_frame_t"


def test_an_event_of_no_known_type_is_counted_as_not_decoded_and_exits_1(jdk, tmp_path):
    f = tmp_path / "foreign.lcm"
    log = lcm.EventLog(str(f), "w", overwrite=True)
    log.write_event(0, "OTHER_TEAM", b"\x01\x02\x03\x04\x05\x06\x07\x08payload")
    log.close()
    p = subprocess.run([*TOOL, "spy", str(f)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 1 and spy_table(p.stdout)["OTHER_TEAM"] == (1, 0, "-"), (p.stdout, p.stderr)


def test_a_damaged_log_is_decoded_as_far_as_it_goes_then_the_damage_named_and_exit_2(jdk, tmp_path):
    r = run_hil(tmp_path, "grasp")
    blob = bytearray(r.log.read_bytes())
    at = blob.index(b"\xed\xa1\xda\x01", len(blob) // 2)  # an event header in the middle (LCM's sync word)
    blob[at:at + 64] = b"\xff" * 64  # a stretch of noise over it: noise inside a payload no reader could see
    bad = tmp_path / "bad.lcm"
    bad.write_bytes(bytes(blob))
    p = subprocess.run([*TOOL, "spy", str(bad)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and "is damaged at byte" in p.stderr and "Traceback" not in p.stderr, p.stderr
    assert spy_table(p.stdout)["total"][1] > 0


def test_the_window_is_refused_in_one_line_where_there_is_no_display(jdk):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    p = subprocess.run([*TOOL, "spy"], capture_output=True, text=True, timeout=300, env=env)
    assert p.returncode == 2 and "no display" in p.stderr and "Traceback" not in p.stderr, p.stderr
