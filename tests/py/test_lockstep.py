"""Lock-step that cannot drift: the firmware process stopped (SIGSTOP) in the
middle of a run on the hub. Each command is matched to its SYNC by the alive
counter the DBC gives DRIVE_CMD (the SYNC counter's low 4 bits), so the
commands the stalled controller sends late are discarded and counted, and
after the stall every command answers its own cycle again: no skew. Before,
the rest of such a run was 5 cycles out of step and 49 % of its cycles sat at
the current limit. Under --realtime the drives' own deadline holds: a stall
longer than plant.cmd_timeout cycles disables them."""
import json
import os
import signal
import subprocess
import time

import cantools
import numpy as np

from conftest import HIL, ROOT, SCENARIOS
from tandem_tools import lcmlog, paramcsv

DBC = cantools.database.load_file(str(ROOT / "firmware" / "proto" / "tandem.dbc"))


def stalled_run(tmp_path, stop_at_s, stall_s, *args):
    """a step-force run on the hub whose firmware is stopped for stall_s, stop_at_s wall seconds in"""
    rep, log = tmp_path / "r.json", tmp_path / "r.lcm"
    p = subprocess.Popen([str(HIL), "run", str(SCENARIOS / "step-force.scn"), "--bus", "hub", "--report", str(rep),
                          "--log", str(log), *args], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    time.sleep(stop_at_s)
    fw = subprocess.run(["pgrep", "-P", str(p.pid), "tandem_fw"], capture_output=True, text=True).stdout.split()
    assert len(fw) == 1, fw
    os.kill(int(fw[0]), signal.SIGSTOP)
    time.sleep(stall_s)
    try:
        os.kill(int(fw[0]), signal.SIGCONT)
    except ProcessLookupError:
        pass  # the run ended during the stall and took its firmware with it
    out = p.communicate(timeout=120)[0]
    return p.returncode, json.loads(rep.read_text()), log, out


def commands(msgs):
    """[(cycle, whether it carries that cycle's SYNC counter)] for every DRIVE_CMD on the bus"""
    out, sync, cycle = [], None, None
    for f in msgs["TANDEM_CAN"]:
        if f.id == 0x080:
            sync, cycle = DBC.decode_message(f.id, bytes(f.data[:f.dlc]))["counter"], f.utime // 1000
        elif f.id == 0x200 and sync is not None:
            out.append((cycle, DBC.decode_message(f.id, bytes(f.data[:f.dlc]))["alive"] == (sync & 0xF)))
    return out


def test_a_stalled_controller_is_back_in_step_after_the_stall_and_the_report_says_so(tmp_path):
    rc, r, log, out = stalled_run(tmp_path, 0.5, 0.3, "--set", "scenario.hold=10", "--cycle-timeout-ms", "50")
    ls = r["lockstep"]
    # the stall is a missed deadline: the run fails (3) and says what came of it
    assert rc == 3 and ls["missed"] >= 1, out
    assert ls["in_step_from"] == ls["last_missed"] + 1 and ls["late_after_in_step"] == 0, ls
    assert r["stale_commands"] == ls["missed"]  # every late command was one of the missed cycles'
    assert "lock-step: the controller missed its deadline" in out and "in step again from cycle" in out
    # no skew: after the cycle that resynchronised (it also took the stalled cycles' late commands), each
    # DRIVE_CMD carries its own cycle's SYNC counter
    msgs, _ = lcmlog.read(log)
    late = sum(1 for cycle, own in commands(msgs) if cycle > ls["in_step_from"] and not own)
    assert late == 0
    # and the loop is as before: held, the step-force figures within their tolerances, no current at the limit
    assert not r["payload_dropped"] and r["final_mode"] == "HOLD"
    judged = [line for line in out.splitlines() if "steady deviation" in line or "spring deflections" in line]
    assert len(judged) == 2 and all(line.startswith("  ok") for line in judged), out
    truth = lcmlog.table(msgs["TANDEM_TRUTH"])
    after = truth["cycle"] > ls["in_step_from"] + 100
    limit = paramcsv.defaults()["plant.current_limit"]
    assert np.mean(np.maximum(abs(truth["i1"][after]), abs(truth["i2"][after])) >= 0.99 * limit) < 0.001


def test_under_realtime_a_stall_past_the_drives_timeout_disables_them(tmp_path):
    rc, r, log, out = stalled_run(tmp_path, 2.0, 1.5, "--set", "scenario.hold=3", "--realtime")
    assert rc == 3, out
    # plant.cmd_timeout = 10 cycles (params.csv): the drives give up 10 cycles after the last command they had
    last = max(c for c, own in commands(lcmlog.read(log)[0]) if own and c < r["drive_timeout_cycle"])
    assert 9 <= r["drive_timeout_cycle"] - last <= 10, (r["drive_timeout_cycle"], last)
    assert "the drives timed out at cycle" in out
    # the deadline is the wall clock's: the run did not wait for the stalled controller (200 cycles after the
    # drives gave up it ends: nothing more to learn), so it is over well inside the 1.5 s stall
    assert r["cycles"] <= r["drive_timeout_cycle"] + 202 and r["cycles"] < 2000 + 1500, r["cycles"]
