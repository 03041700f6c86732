"""./tandem log on a HIL run's log: what info counts agrees with the run's own
report and with LCM's own reader (lcm.EventLog), csv carries every sample
with its unit in the header, and damaged or foreign input is named with its
place instead of a crash (the damage a log meets: an event length set to
0x7fffffff, a log cut in half, a stretch of zeros, a folder, text)."""
import csv
import io
import json
import re
import struct
import subprocess
import sys

import lcm
import pytest

from tandem_tools.bench.log import plain_eventlog as lcm_counts  # events per channel by LCM's own reader
from conftest import ROOT

TOOL = [sys.executable, "-m", "tandem_tools", "log"]


def log_tool(*args, timeout=60):
    return subprocess.run([*TOOL, *map(str, args)], capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    from conftest import run_hil
    d = tmp_path_factory.mktemp("logtool")
    r = run_hil(d, "transport", "--bus", "inproc")
    assert r.rc == 0, r.out
    return r


def test_info_counts_every_channel_as_lcm_reads_them_at_the_rates_of_the_run(run):
    p = log_tool("info", run.log, "--json", "-")
    assert p.returncode == 0, p.stderr
    res = json.loads(p.stdout)
    counts = lcm_counts(run.log)
    assert {ch: c["count"] for ch, c in res["channels"].items()} == counts
    cycles = run.report["cycles"]
    assert res["channels"]["TANDEM_TRUTH"]["count"] == res["channels"]["TANDEM_CTL"]["count"] == cycles
    # one sample per 1 ms control period (docs/protocol.md), no gaps in a lock-step run
    assert res["channels"]["TANDEM_TRUTH"]["rate_hz"] == pytest.approx(1000.0, rel=1e-3)
    assert res["channels"]["TANDEM_TRUTH"]["gaps"] == 0
    assert res["channels"]["TANDEM_TRUTH"]["type"] == "truth_t"
    assert res["parameters"]["scenario"]["scenario.distance"] == pytest.approx(0.1)
    assert res["events_by_kind"]["mode"] >= 4 and not res["damage"]


@pytest.mark.parametrize("scenario", sorted(f.stem for f in (ROOT / "hil" / "scenarios").glob("*.scn")))
def test_info_on_every_scenarios_log_gives_the_counts_and_rates_of_its_run(scenario, tmp_path):
    from conftest import run_hil
    r = run_hil(tmp_path, scenario)
    assert r.report is not None, r.out
    p = log_tool("info", r.log, "--json", "-")
    assert p.returncode == 0, p.stderr
    res = json.loads(p.stdout)
    assert {ch: c["count"] for ch, c in res["channels"].items()} == lcm_counts(r.log)
    truth = res["channels"]["TANDEM_TRUTH"]
    # one truth sample per control cycle the report counts, at the 1 kHz period, no gap (lock-step)
    assert truth["count"] == r.report["cycles"] and truth["gaps"] == 0
    assert truth["rate_hz"] == pytest.approx(1000.0, rel=1e-3)
    assert res["parameters"]["count"] > 50 and not res["damage"]


def test_csv_holds_every_sample_with_units_in_its_header(run, tmp_path):
    out = tmp_path / "truth.csv"
    p = log_tool("csv", run.log, "TANDEM_TRUTH", "-o", out)
    assert p.returncode == 0, p.stderr
    rows = list(csv.reader(out.open()))
    head = rows[0]
    assert head[0] == "t [s]" and "x_m [m]" in head and "f1 [N]" in head and "i1 [A]" in head
    assert len(rows) - 1 == run.report["cycles"]
    # the values are LCM's: the last payload position as the lcm package decodes it
    from tandem_tools import lcmlog
    msgs, _ = lcmlog.read(run.log)
    last = msgs["TANDEM_TRUTH"][-1]
    assert float(rows[-1][head.index("x_m [m]")]) == pytest.approx(last.x_m, rel=1e-8)
    # the controller's u1 is a force, and says so
    p = log_tool("csv", run.log, "TANDEM_CTL", "--fields", "u1,u2", "--from", "1.0", "--to", "1.0999")
    table = list(csv.reader(io.StringIO(p.stdout)))
    assert table[0] == ["t [s]", "u1 [N]", "u2 [N]"] and len(table) - 1 == 100


def test_show_refuses_an_unknown_channel_or_field_naming_what_there_is(run):
    p = log_tool("show", run.log, "TANDEM_NOPE")
    assert p.returncode == 2 and "no channel 'TANDEM_NOPE'" in p.stderr and "TANDEM_TRUTH" in p.stderr
    p = log_tool("show", run.log, "TANDEM_TRUTH", "--fields", "x_m,warp")
    assert p.returncode == 2 and "no field warp" in p.stderr and "x_m" in p.stderr
    p = log_tool("show", run.log, "TANDEM_TRUTH", "--limit", "3")
    assert p.returncode == 0 and len(p.stdout.splitlines()) == 1 + 3 + 1  # header, rows, "... more rows"


def damaged(tmp_path, run, name, edit):
    blob = bytearray(run.log.read_bytes())
    edit(blob)
    f = tmp_path / f"{name}.lcm"
    f.write_bytes(bytes(blob))
    return f


def test_a_damaged_log_is_read_as_far_as_it_goes_and_each_damage_named_with_its_offset(run, tmp_path):
    total = sum(lcm_counts(run.log).values())
    # the length of the first event's data set to 0x7fffffff (bytes 24..27 of its header)
    f = damaged(tmp_path, run, "length", lambda b: b.__setitem__(slice(24, 28), struct.pack(">I", 0x7FFFFFFF)))
    p = log_tool("info", f, "--json", "-")
    res = json.loads(p.stdout)
    assert p.returncode == 0 and res["damage"][0]["offset"] == 0 and "0x7fffffff" not in p.stderr
    assert "2147483647 data bytes" in res["damage"][0]["what"] and res["events"] == total - 1
    # cut in half: everything before the cut, the cut named
    f = damaged(tmp_path, run, "half", lambda b: b.__delitem__(slice(len(b) // 2, None)))
    p = log_tool("info", f, "--json", "-")
    res = json.loads(p.stdout)
    assert p.returncode == 0 and len(res["damage"]) == 1 and 0 < res["events"] < total
    assert res["damage"][0]["offset"] > f.stat().st_size - 2000
    # 4 KiB of zeros in the middle: read on after it, at the next event
    mid = len(run.log.read_bytes()) // 2
    f = damaged(tmp_path, run, "zeros", lambda b: b.__setitem__(slice(mid, mid + 4096), bytes(4096)))
    p = log_tool("info", f, "--json", "-")
    res = json.loads(p.stdout)
    assert p.returncode == 0 and res["events"] > total - 200 and "skipped to the next event" in res["damage"][0]["what"]
    # show and csv still give what is there, then say where it broke and exit 2
    p = log_tool("csv", f, "TANDEM_TRUTH")
    assert p.returncode == 2 and "damaged at byte" in p.stderr and p.stdout.startswith("t [s],")
    assert len(p.stdout.splitlines()) > run.report["cycles"] - 200


def test_a_replay_of_a_damaged_log_is_refused_naming_the_place_instead_of_crashing_or_passing(run, tmp_path):
    # before: liblcm's reader allocated 2 GiB for the damaged length and crashed; a log cut in half replayed
    # "successfully" over half the cycles
    from conftest import HIL
    bad = damaged(tmp_path, run, "len", lambda b: b.__setitem__(slice(24, 28), struct.pack(">I", 0x7FFFFFFF)))
    # cut inside the data of an event in the middle (found by LCM's sync word), not inside a header
    half = damaged(tmp_path, run, "cut",
                   lambda b: b.__delitem__(slice(b.index(b"\xed\xa1\xda\x01", len(b) // 2) + 40, None)))
    for f, where in ((bad, "damaged at byte 0:"), (half, "nothing readable after it"), (tmp_path, "is a folder")):
        p = subprocess.run([str(HIL), "replay", str(f)], capture_output=True, text=True, timeout=120)
        assert p.returncode == 2 and where in p.stderr, (f, p.returncode, p.stderr)
    p = subprocess.run([str(HIL), "replay", str(run.log)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr


def test_a_gap_cut_into_a_log_is_found(run, tmp_path):
    # 100 ms of events taken out of the middle (at event boundaries: the file stays whole)
    from tandem_tools import lcmfile
    log = lcmfile.read(run.log)
    blob = run.log.read_bytes()
    t_cut = 1_000_000  # us
    a = next(e for e in log.events if e.timestamp >= t_cut)
    b = next(e for e in log.events if e.timestamp >= t_cut + 100_000)
    f = tmp_path / "gap.lcm"
    f.write_bytes(blob[:a.offset] + blob[b.offset:])
    res = json.loads(log_tool("info", f, "--json", "-").stdout)
    assert not res["damage"]
    # every cyclic channel, TANDEM_CAN too (several frames share each cycle's time: its period is between them)
    for ch in ("TANDEM_TRUTH", "TANDEM_CTL", "TANDEM_CAN"):
        c = res["channels"][ch]
        assert c["gaps"] == 1 and c["largest_gap_s"] == pytest.approx(0.101, abs=0.0015), (ch, c)


def test_what_is_not_a_log_is_refused_in_one_line(tmp_path):
    text = tmp_path / "notes.txt"
    text.write_text("not a log\n" * 10)
    empty = tmp_path / "empty.lcm"
    empty.write_bytes(b"")
    cases = {"missing": (tmp_path / "none.lcm", "no file"), "folder": (tmp_path, "is a folder"),
             "text": (text, "is not an LCM log"), "empty": (empty, "nothing readable")}
    for name, (path, why) in cases.items():
        p = log_tool("info", path)
        assert p.returncode == 2 and why in p.stderr and "Traceback" not in p.stderr, (name, p.stderr)


def test_a_foreign_channel_is_listed_as_unknown(tmp_path):
    f = tmp_path / "foreign.lcm"
    log = lcm.EventLog(str(f), "w", overwrite=True)
    for k in range(3):
        log.write_event(1000 * k, "OTHER_TEAM", b"\x01\x02\x03\x04\x05\x06\x07\x08payload")
    log.close()
    p = log_tool("info", f, "--json", "-")
    res = json.loads(p.stdout)
    assert p.returncode == 0 and res["channels"]["OTHER_TEAM"] == {**res["channels"]["OTHER_TEAM"],
                                                                  "type": "unknown", "count": 3}


def test_can_decode_reads_a_tandem_log_and_names_bad_captures_without_a_traceback(run, tmp_path):
    tool = [sys.executable, "-m", "tandem_tools", "can", "decode"]
    p = subprocess.run([*tool, str(run.log)], capture_output=True, text=True, timeout=120)
    # every TANDEM_CAN frame of the log, decoded with the DBC (before: "No read support for unknown log format")
    assert p.returncode == 0 and f"# {lcm_counts(run.log)['TANDEM_CAN']} frames" in p.stderr, p.stderr
    assert " SYNC " in p.stdout and " DRIVE_CMD " in p.stdout
    cut = tmp_path / "cut.log"
    cut.write_text("(1.000000) can0 080#01\n(1.000100) can0 18")  # Ctrl-C in the middle of a line
    nonutf = tmp_path / "bytes.log"
    nonutf.write_bytes(b"\xff\xfe\x00 not text")
    blf = tmp_path / "empty.blf"
    blf.write_bytes(b"")
    badblf = tmp_path / "bad.blf"
    badblf.write_bytes(b"not a blf header at all")
    other = tmp_path / "report.json"
    other.write_text("{}")
    half = damaged(tmp_path, run, "halfcan", lambda b: b.__delitem__(slice(len(b) // 2, None)))
    cases = [(cut, 2, "stops being readable after frame 1"), (nonutf, 2, "stops being readable after frame 0"),
             (half, 2, "stops being readable at byte"), (blf, 2, "is empty"),
             (badblf, 2, "cannot be read as its extension says"),
             (other, 2, "unknown log format"), (tmp_path, 2, "is a folder"), (tmp_path / "no.log", 2, "no file")]
    for path, rc, why in cases:
        p = subprocess.run([*tool, str(path)], capture_output=True, text=True, timeout=60)
        assert p.returncode == rc and why in p.stderr and "Traceback" not in p.stderr, (path, p.returncode, p.stderr)


def test_mcap_holds_every_channel_with_a_schema_and_the_same_messages(run, tmp_path):
    from mcap.reader import make_reader
    out = tmp_path / "run.mcap"
    p = log_tool("mcap", run.log, "-o", out)
    assert p.returncode == 0, p.stderr
    reader = make_reader(out.open("rb"))
    summary = reader.get_summary()
    topics = {c.topic: summary.statistics.channel_message_counts[i] for i, c in summary.channels.items()}
    assert topics == lcm_counts(run.log)
    schemas = {s.name: json.loads(s.data) for s in summary.schemas.values()}
    assert schemas["tandem.truth_t"]["properties"]["i1"]["description"] == "[A]"
    assert schemas["tandem.ctl_state_t"]["properties"]["u1"]["description"] == "[N]"
    # the messages are the log's: the last payload position and its time, as LCM's reader has them
    last = None
    for sch, ch, msg in reader.iter_messages(topics=["TANDEM_TRUTH"]):
        last = (msg.log_time, json.loads(msg.data))
    ev = [e for e in lcm.EventLog(str(run.log), "r") if e.channel == "TANDEM_TRUTH"][-1]
    from tandem_tools import lcmlog
    truth = lcmlog.decoders()["TANDEM_TRUTH"].decode(ev.data)
    assert last[0] == ev.timestamp * 1000 and last[1]["x_m"] == truth.x_m and last[1]["cycle"] == truth.cycle


def test_plot_draws_the_run_with_the_controllers_modes_from_its_heartbeat(run, tmp_path):
    p = log_tool("plot", run.log, "--out", tmp_path / "plots")
    png = tmp_path / "plots" / (run.log.stem + ".png")
    assert p.returncode == 0 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 30000, p.stderr
    # the mode bands come from HB_CTRL on the bus: the run's own mode events, in order, at their times
    import cantools
    from tandem_tools import lcmlog, runplot
    msgs, _ = lcmlog.read(run.log)
    bands = runplot.modes(msgs["TANDEM_CAN"], cantools.database.load_file(str(ROOT / "firmware/proto/tandem.dbc")))
    events = [(e.utime * 1e-6, e.text.split()[-1]) for e in msgs["TANDEM_EVENT"] if e.kind == "mode"]
    bands = [b for k, b in enumerate(bands) if not (k == 0 and b[2] == "IDLE")]  # the boot-up heartbeat's, if logged
    assert [n for _, _, n in bands] == [n for _, n in events]
    for (t0, _, _), (te, _) in zip(bands, events):
        assert abs(t0 - te) <= 0.0015
    # a log that is not a run's
    other = tmp_path / "foreign.lcm"
    lg = lcm.EventLog(str(other), "w", overwrite=True)
    lg.write_event(0, "OTHER", b"12345678x")
    lg.close()
    p = log_tool("plot", other)
    assert p.returncode == 2 and "neither TANDEM_TRUTH nor TANDEM_BUS" in p.stderr


def test_a_hil_run_with_plot_leaves_its_log_and_its_picture_and_keeps_its_exit_code(tmp_path):
    out = tmp_path / "pics"
    p = subprocess.run([str(ROOT / "tandem"), "hil", "run", "grasp", "--bus", "inproc", "--quiet", "--plot", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert (out / "grasp.lcm").stat().st_size > 0 and (out / "grasp.png").read_bytes()[:4] == b"\x89PNG"
    # a refused run still exits 4, with its picture
    p = subprocess.run([str(ROOT / "tandem"), "hil", "run", "grasp", "--bus", "inproc", "--quiet", "--plot", str(out),
                        "--set", "ctl.f_in=0.2"], capture_output=True, text=True, timeout=300)
    assert p.returncode == 4 and (out / "grasp.png").exists(), p.stderr


def test_can_decode_names_states_by_the_dbc_and_writes_real_csv(run):
    tool = [sys.executable, "-m", "tandem_tools", "can", "decode", str(run.log)]
    p = subprocess.run(tool, capture_output=True, text=True, timeout=120)
    assert "HB_CTRL     state=HOLD fault=NONE" in p.stdout  # the DBC's value tables, not numbers
    p = subprocess.run([*tool, "--csv"], capture_output=True, text=True, timeout=120)
    rows = list(csv.reader(io.StringIO(p.stdout)))
    assert rows[0] == ["t [s]", "id", "message", "signal", "value", "name", "unit"]
    assert all(len(r) == 7 for r in rows)
    hb = [r for r in rows[1:] if r[2] == "HB_CTRL" and r[3] == "state"]
    assert hb and {r[5] for r in hb} >= {"APPROACH", "GRASP", "HOLD", "MOVE"}
    # a value with its unit, as the DBC gives it
    assert any(r[2] == "DRIVE_CMD" and r[3] == "current1" and r[6] == "A" for r in rows[1:])


def test_a_realtime_run_publishes_its_log_live_on_lcm_udpm_over_loopback(tmp_path):
    # udpm needs a multicast route: a network namespace of its own, with one on its loopback
    probe = subprocess.run(["unshare", "-n", "sh", "-c", "ip link set lo up && ip route add 224.0.0.0/4 dev lo"],
                           capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.skip(f"no network namespace with a multicast route here: {probe.stderr.strip()}")
    from conftest import HIL, SCENARIOS
    url = "udpm://239.255.76.67:7667?ttl=0"
    heard, log = tmp_path / "heard.json", tmp_path / "run.lcm"
    script = (f"ip link set lo up && ip route add 224.0.0.0/4 dev lo && "
              f"{sys.executable} -m tandem_tools log watch --lcm-url '{url}' --json {heard} "
              f"--quiet-exit 2 --duration 60 > {tmp_path / 'watch.txt'} & "
              f"while [ ! -e {heard}.ready ]; do sleep 0.05; done; "
              f"{HIL} run {SCENARIOS / 'grasp.scn'} --bus inproc --realtime --quiet --lcm-url '{url}' --log {log}; "
              f"rc=$?; wait; exit $rc")
    p = subprocess.run(["unshare", "-n", "sh", "-c", script], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr
    got, logged = json.loads(heard.read_text()), lcm_counts(log)
    assert set(got) == set(logged)
    for ch, n in logged.items():
        # the same messages, live; a loaded machine may lose a few datagrams of the 1 kHz channels
        # (5 % measured while a build ran beside the test on 2 cores)
        assert got[ch] >= (n if n < 100 else 0.9 * n), (ch, got[ch], n)
    # ./tandem log watch said where the run was as it went: the modes as they came, rates near 1 kHz
    shown = (tmp_path / "watch.txt").read_text()
    assert "controller mode HOLD" in shown and "mode=HOLD" in shown, shown
    rates = [float(m) for m in re.findall(r"TANDEM_TRUTH\s+\d+\s+([\d.]+) Hz", shown)]
    assert rates and 900 < max(rates) < 1100, shown


def test_plot_draws_what_a_damaged_log_holds_and_a_fifo_is_refused_without_waiting(run, tmp_path):
    # a data length of 2^31 - 1 in the first event (liblcm's own reader crashed on it), a TANDEM_PARAMS body
    # that does not decode: plotted from what is readable, exit 2 with the damage named
    from tandem_tools import lcmfile
    bad_len = damaged(tmp_path, run, "bad_len", lambda b: b.__setitem__(slice(24, 28), (0x7FFFFFFF).to_bytes(4, "big")))
    ev = next(e for e in lcmfile.read(run.log).events if e.channel == "TANDEM_PARAMS")
    body = ev.offset + lcmfile.HEADER.size + len(ev.channel) + 8  # past the type's fingerprint
    bad_params = damaged(tmp_path, run, "bad_params", lambda b: b.__setitem__(slice(body, body + 8), b"\xff" * 8))
    for log, said in ((bad_len, "is damaged at byte 0"), (bad_params, "")):
        p = log_tool("plot", log, "--out", tmp_path / "p")
        assert p.returncode in (0, 2) and "Traceback" not in p.stderr and said in p.stderr, p.stderr
        assert (tmp_path / "p" / f"{log.stem}.png").stat().st_size > 10_000
    assert log_tool("plot", bad_len, "--out", tmp_path / "p").returncode == 2
    fifo = tmp_path / "pipe.lcm"
    import os
    os.mkfifo(fifo)
    for verb in (["show", fifo, "TANDEM_CTL"], ["csv", fifo, "TANDEM_CTL"], ["plot", fifo], ["mcap", fifo]):
        p = log_tool(*verb, timeout=30)
        assert p.returncode == 2 and "not a regular file" in p.stderr, (verb, p.stderr)
