"""./tandem sweep: a spec's runs on Dask, the same table wherever they ran."""
import csv
import json
import subprocess
import sys
import time

import pytest

from conftest import BUILD, ROOT

PY = sys.executable
CLI = [PY, "-m", "tandem_tools", "sweep"]
DASK = str(ROOT / ".venv" / "bin" / "dask") if (ROOT / ".venv" / "bin" / "dask").exists() else "dask"

SPEC_100 = """
scenarios = ["grasp", "vibration", "transport", "step-force", "drop"]
numeric = "alternate"
seeds = [1, 2]
draws = 10
draw_seed = 42
squeeze = [0.2, 0.6]
[params]
"plant.payload_mass" = { range = [0.2, 1.5] }
"plant.k1" = { range = [400, 4000], log = true }
"plant.k2" = { range = [400, 4000], log = true }
"plant.c1" = { range = [0.1, 4] }
"plant.c2" = { range = [0.1, 4] }
"ctl.alloc" = { values = [-1, 0.3, 0.5, 0.7] }
[poles]
payload = { omega = [20, 45], zeta = [0.8, 1.2] }
arms = { omega = [100, 160], zeta = [0.9, 1.1] }
"""


def table(path):
    """The table without its wall-clock column (how long a run took is the
    machine's, not the run's)."""
    with open(path) as f:
        return [{k: v for k, v in r.items() if k != "wall_s"} for r in csv.DictReader(f)]


@pytest.fixture
def dask_cluster(tmp_path):
    """A real `dask scheduler` and two `dask worker` processes on loopback."""
    sched_file = tmp_path / "scheduler.json"
    common = ["--no-dashboard"]
    procs = [subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--scheduler-file", str(sched_file), *common],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        for _ in range(300):
            if sched_file.exists() and sched_file.stat().st_size > 0:
                break
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        for _ in range(2):
            procs.append(subprocess.Popen([DASK, "worker", "--scheduler-file", str(sched_file), "--nthreads", "1",
                                           "--host", "127.0.0.1", *common],
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from dask.distributed import Client
        with Client(address, timeout=30) as c:
            c.wait_for_workers(2, timeout=60)
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


def test_a_real_scheduler_with_two_workers_gives_the_local_clusters_table(tmp_path, dask_cluster):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC_100)
    remote, local = tmp_path / "remote.csv", tmp_path / "local.csv"
    a = subprocess.run([*CLI, str(spec), "--scheduler", dask_cluster, "--out", str(remote)],
                       capture_output=True, text=True, timeout=900)
    b = subprocess.run([*CLI, str(spec), "--workers", "2", "--out", str(local)],
                       capture_output=True, text=True, timeout=900)
    assert a.returncode in (0, 1) and b.returncode == a.returncode, a.stderr + b.stderr
    assert "100 runs" in a.stderr and "100 runs" in b.stderr
    ta, tb = table(remote), table(local)
    assert len(ta) == 100
    assert ta == tb
    # the runs were real: most passed, each outcome is one the HIL gives
    assert sum(r["outcome"] == "passed" for r in ta) >= 50
    assert {r["outcome"] for r in ta} <= {"passed", "refused", "failed"}


def test_the_table_can_be_parquet_and_holds_the_same_rows(tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC_100.replace("draws = 10", "draws = 1").replace("seeds = [1, 2]", "seeds = [1]"))
    out = tmp_path / "t.parquet"
    r = subprocess.run([*CLI, str(spec), "--workers", "1", "--out", str(out)], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode in (0, 1), r.stderr
    t = pq.read_table(str(out)).to_pylist()
    assert [row["scenario"] for row in t] == ["grasp", "vibration", "transport", "step-force", "drop"]
    assert all(row["outcome"] in ("passed", "refused", "failed") for row in t)


@pytest.mark.parametrize("text, key", [
    ('scenarios = ["grasp", "nonesuch"]\n', "nonesuch"),
    ('scenarios = "all"\ndraws = 2\n[params]\n"plant.nonesuch" = "schema"\n', "plant.nonesuch"),
    ('scenarios = "all"\ndraws = 2\n[params]\n"plant.k1" = { range = [5000, 300] }\n', "plant.k1"),
    ('scenarios = "all"\n[params]\n"plant.k1" = { range = [300, 5000] }\n', "draws"),
    ('scenarios = "all"\nnumeric = ["double"]\n', "double"),
    ("this is = = not toml\n", "spec"),
    # the review's tracebacks: malformed ranges and values, seeds, poles, squeeze; values outside params.csv
    ('draws = 2\n[params]\n"plant.k1" = { range = [1] }\n', "two numbers"),
    ('draws = 2\n[params]\n"plant.k1" = { range = ["a", "b"] }\n', "two numbers"),
    ('[params]\n"plant.k1" = { values = 5 }\n', "list of numbers"),
    ('draws = 2\n[params]\n"plant.k1" = { range = [300, 5000], lg = true }\n', "not lg"),
    ('[params]\n"plant.k1" = -5\n', "range [100, 20000]"),
    ('draws = 2\n[params]\n"plant.k1" = { range = [300, 1e9] }\n', "range [100, 20000]"),
    ('draw_seed = "x"\n', "draw_seed"),
    ('draw_seed = 1.5\n', "draw_seed"),
    ('seeds = 1000000000\n', "seeds"),
    ('draws = true\n', "draws"),
    ('squeeze = [0.5, "a"]\n', "squeeze"),
    ('draws = 1\n[poles]\npayload = { omega = [0, 50], zeta = [0.5, 1] }\n', "omega"),
    ('scenarios = "all"\nseeds = 1000\ndraws = 1000\n', "at most 100000"),
])
def test_a_bad_spec_exits_2_naming_what_is_wrong_and_runs_nothing(tmp_path, text, key):
    spec = tmp_path / "bad.toml"
    spec.write_text(text)
    r = subprocess.run([*CLI, str(spec), "--out", str(tmp_path / "t.csv")], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2, r.stdout + r.stderr
    assert key in r.stderr
    assert not (tmp_path / "t.csv").exists()


def test_a_scheduler_that_is_not_one_or_a_folder_for_a_spec_is_one_line_and_runs_nothing(tmp_path):
    import socket
    import threading
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(4)

    def http_400():  # any TCP service that is not Dask: it answers the handshake with an HTTP error
        for _ in range(4):
            try:
                c, _ = srv.accept()
            except OSError:
                return
            c.recv(100)
            c.sendall(b"HTTP/1.1 400 Bad Request\r\n\r\n")
            c.close()
    threading.Thread(target=http_400, daemon=True).start()
    spec = tmp_path / "ok.toml"
    spec.write_text('scenarios = ["grasp"]\n')
    cases = [([str(spec), "--scheduler", "garbage"], "tcp://HOST:PORT"),
             ([str(spec), "--scheduler", f"tcp://127.0.0.1:{srv.getsockname()[1]}"], "did not answer as a Dask"),
             ([str(tmp_path)], "is a folder"),
             ([str(spec), "--plot", "/proc/nonesuch"], "cannot write plots")]
    try:
        for args, why in cases:
            r = subprocess.run([*CLI, *args, "--out", str(tmp_path / "t.csv")], capture_output=True, text=True,
                               timeout=120)
            assert r.returncode == 2 and why in r.stderr and "Traceback" not in r.stderr, (args, r.stderr)
            assert not (tmp_path / "t.csv").exists()
    finally:
        srv.close()


def test_help_tells_what_a_sweep_is_and_how_to_point_it_at_a_scheduler():
    r = subprocess.run([*CLI, "--help"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0
    for word in ("SPEC", "--scheduler", "--out", "--plot", ".parquet"):
        assert word in r.stdout
    assert (BUILD / "hil" / "tandem_hil").exists()


def test_runs_served_one_after_another_in_one_process_give_the_logs_and_reports_of_separate_processes(tmp_path):
    """`tandem_hil serve` (what a sweep's worker keeps for all its runs): each run leaves nothing behind for
    the next, so every log is byte for byte and every report figure for figure what a process of its own
    gives; a bad request, and one that would change the process for the runs after it, is answered and the
    server goes on."""
    from conftest import HIL, SCENARIOS
    runs = [["vibration", "--seed", "3"], ["transport", "--numeric", "fixed", "--set", "plant.k1=2000"],
            ["vibration", "--seed", "3"]]

    def cmd(i, r, where):
        return ["run", str(SCENARIOS / f"{r[0]}.scn"), "--bus", "inproc", "--quiet", *r[1:],
                "--report", str(tmp_path / f"{where}{i}.json"), "--log", str(tmp_path / f"{where}{i}.lcm")]
    for i, r in enumerate(runs):
        subprocess.run([str(HIL), *cmd(i, r, "own")], check=True, capture_output=True, timeout=300)
    requests = [json.dumps(cmd(i, r, "served")) for i, r in enumerate(runs)]
    requests.insert(1, "[1, 2]")
    requests.insert(2, json.dumps(["run", str(SCENARIOS / "transport.scn"), "--realtime"]))
    p = subprocess.run([str(HIL), "serve"], input="\n".join(requests) + "\n", capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    replies = [json.loads(l) for l in p.stdout.splitlines()]
    assert [r["rc"] for r in replies] == [0, 2, 2, 0, 0], replies
    assert "JSON array of strings" in replies[1]["text"]
    assert "not --realtime" in replies[2]["text"]  # it would leave the process real-time for the runs after it
    assert "PASSED" in replies[0]["text"]

    def figures(path):
        r = json.loads(path.read_text())
        return {k: v for k, v in r.items() if k not in ("wall_s", "timing")}
    for i in range(len(runs)):
        assert (tmp_path / f"served{i}.lcm").read_bytes() == (tmp_path / f"own{i}.lcm").read_bytes(), i
        assert figures(tmp_path / f"served{i}.json") == figures(tmp_path / f"own{i}.json"), i


def test_a_run_that_takes_its_server_down_is_run_again_alone_and_its_row_says_what_happened(tmp_path):
    """A stand-in for a tandem_hil whose run crashes (a script, since no real run is known to crash): its
    `serve` dies on the request, as a server that aborts mid-run does, taking the run's output with it. The
    run is repeated in a process of its own, whose exit status and message are the row's."""
    sys.path.insert(0, str(ROOT / "tools"))
    from tandem_tools import sweep
    fake = tmp_path / "tandem_hil"
    fake.write_text("#!/bin/sh\nif [ \"$1\" = serve ]; then read -r line; kill -ABRT $$; fi\n"
                    "echo 'tandem_hil: ODE: LCP internal error' >&2; exit 3\n")
    fake.chmod(0o755)
    rc, text, report = sweep.served_run([str(fake), "run", "x.scn"], tmp_path / "r.json", timeout=60)
    assert rc == 3 and "LCP internal error" in text and report == {}, (rc, text)
