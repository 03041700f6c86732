"""./tandem params over the hub: a live controller's parameters written and
read back as a bench does it (HOST_CMD PARAM_WRITE / PARAM_READ), a bad file
refused before anything is sent."""
import subprocess
import sys
import time

from conftest import BUILD, ROOT, SCENARIOS

TOOL = [sys.executable, "-m", "tandem_tools", "params"]


def params(*args):
    return subprocess.run([*TOOL, *args], capture_output=True, text=True, timeout=120)


def values(path):
    out = {}
    for line in path.read_text().splitlines()[1:]:
        col = line.split(",")
        out[col[0]] = float(col[2])
    return out


def test_params_written_over_the_hub_read_back_and_a_bad_value_changes_nothing(tmp_path, hub):
    bus = f"hub:127.0.0.1:{hub}"
    # a held payload on a realtime run: the controller holds still for 12 s
    run = subprocess.Popen([str(BUILD / "hil" / "tandem_hil"), "run", str(SCENARIOS / "step-force.scn"), "--bus", bus,
                            "--realtime", "--set", "scenario.hold=12", "--report", str(tmp_path / "r.json")],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        time.sleep(3.0)  # past the grasp
        before = tmp_path / "before.csv"
        p = params("read", str(before), "--bus", bus)
        assert p.returncode == 0, p.stderr
        old = values(before)
        assert old["model.k1"] == 800 and old["ctl.f_in"] == 8  # params.csv's defaults, off the wire
        # a calibration's rows (params.csv's format; model.* only, near the testbed's)
        cal = tmp_path / "cal.csv"
        cal.write_text("name,unit,default,min,max,description\n"
                       "model.k1,N/m,812.5,100,20000,fitted\nmodel.c2,N*s/m,2.25,0,20,fitted\n"
                       "model.coulomb1,N,1.375,0,5,fitted\n")
        p = params("write", str(cal), "--bus", bus)
        assert p.returncode == 0, p.stderr
        assert "3 parameters written and read back" in p.stderr
        after = tmp_path / "after.csv"
        assert params("read", str(after), "--bus", bus).returncode == 0
        new = values(after)
        assert (new["model.k1"], new["model.c2"], new["model.coulomb1"]) == (812.5, 2.25, 1.375)
        assert {k: v for k, v in new.items() if k not in ("model.k1", "model.c2", "model.coulomb1")} == \
            {k: v for k, v in old.items() if k not in ("model.k1", "model.c2", "model.coulomb1")}
        # one row out of params.csv's range: refused, the key named, nothing sent
        bad = tmp_path / "bad.csv"
        bad.write_text("name,unit,default,min,max,description\nmodel.k2,N/m,950,100,20000,\n"
                       "model.M,kg,900,0.01,100,a typo\n")
        p = params("write", str(bad), "--bus", bus)
        assert p.returncode == 2
        assert "'model.M' = 900 is out of range" in p.stderr and "nothing was written" in p.stderr
        again = tmp_path / "again.csv"
        assert params("read", str(again), "--bus", bus).returncode == 0
        assert values(again) == new  # model.k2 of the same file was not written either
        # a file the controller refuses part of is rolled back whole: model.k1 is taken, then ctl.law is refused
        # while a payload is held (another law's hand targets differ; docs/control-law.md), and k1 goes back
        part = tmp_path / "part.csv"
        part.write_text("name,unit,default,min,max,description\nmodel.k1,N/m,830,100,20000,\n"
                        "ctl.law,-,2,0,5,\n")
        p = params("write", str(part), "--bus", bus)
        assert p.returncode == 1, p.stderr
        assert "refused ctl.law = 2: WRONG_STATE" in p.stderr and "rolled back: nothing changed" in p.stderr
        last = tmp_path / "last.csv"
        assert params("read", str(last), "--bus", bus).returncode == 0
        assert values(last) == new
    finally:
        run.terminate()
        run.wait(timeout=30)


def test_params_refuse_bad_files_and_buses_with_one_line_each(tmp_path):
    dup = tmp_path / "dup.csv"
    dup.write_text("name,unit,default\nmodel.k1,N/m,900\nmodel.k1,N/m,950\n")
    binary = tmp_path / "rand.bin"
    binary.write_bytes(bytes(range(256)) * 8)
    snan = tmp_path / "snan.csv"
    snan.write_text("name,unit,value\nmodel.k1,N/m,sNaN\n")
    for args, code, words in ((["write", str(dup), "--bus", "hub:127.0.0.1:1"], 2, "'model.k1' again"),
                              (["write", str(snan), "--bus", "hub:127.0.0.1:1"], 2, "needs a number, got 'sNaN'"),
                              (["write", "/dev/zero", "--bus", "hub:127.0.0.1:1"], 2, "not a regular file"),
                              (["write", str(binary), "--bus", "hub:127.0.0.1:1"], 2, "cannot read"),
                              (["read", "--bus", "hub:127.0.0.1:1"], 3, "nothing answers"),
                              (["read", "--bus", "hub:127.0.0.1"], 2, "expected hub:HOST:PORT"),
                              (["read", "/nonexistent/x.csv", "--bus", "hub:127.0.0.1:1"], 2, "cannot write")):
        p = params(*args)
        assert p.returncode == code, (args, p.returncode, p.stderr)
        assert words in p.stderr and "Traceback" not in p.stderr, (args, p.stderr)
        assert len(p.stderr.splitlines()) <= 2, (args, p.stderr[:500])  # no flood of retries
