"""A bench driven from its bus: `tandem_hil plant` runs the simulated testbed as plant nodes only (drives,
sensor node, the SYNC master on the wall clock: the stand-in for a real rig), a controller process sits on
the same hub, and `./tandem ctl` sends it one host command at a time, as a person at a bench would, printing
the reply and the mode the controller ends in (from its authenticated heartbeat). The plant judges nothing;
the modes come from the controller's own heartbeat, as on a real bench."""
import re
import subprocess
import time

import pytest

from conftest import BUILD, FIFO, HIL, ctl


@pytest.fixture
def bench(tmp_path, request):
    """a hub, a controller and the plant nodes (with the test's --set) on it: yields the bus URL"""
    hub = subprocess.Popen([*FIFO, str(BUILD / "host" / "tandem_hub"), "--port", "0"], stdout=subprocess.PIPE,
                           text=True)
    port = re.search(r":(\d+)$", hub.stdout.readline().strip()).group(1)
    url = f"hub:127.0.0.1:{port}"
    sets = getattr(request, "param", [])
    fw = subprocess.Popen([*FIFO, str(BUILD / "firmware" / "tandem_fw_float"), "--bus", url])
    plant = subprocess.Popen([str(HIL), "plant", "--bus", url, "--quiet", *[w for s in sets for w in ("--set", s)]],
                             stdout=subprocess.PIPE, text=True)
    yield url
    plant.terminate()
    out = plant.communicate(timeout=30)[0]
    fw.terminate()
    fw.wait(timeout=10)
    hub.terminate()
    hub.wait(timeout=10)
    assert plant.returncode == 0 and "plant on " in out, out  # SIGTERM ends it as asked, summary said


def test_ctl_grasp_move_release_and_idle_each_say_the_mode_reached(bench):
    r = ctl(bench, "status")
    assert r.returncode == 0 and r.stdout.startswith("mode IDLE") and "build CTL float" in r.stdout, r.stderr
    steps = [("grasp", "HOLD"), ("move 0.01", "HOLD"), ("step 0.002", "HOLD"), ("squeeze 9", "HOLD"),
             ("release", "IDLE"), ("idle", "IDLE")]
    for verb, mode in steps:
        r = ctl(bench, *verb.split())
        assert r.returncode == 0, (verb, r.stdout, r.stderr)
        assert r.stdout.strip().endswith(f"taken; mode {mode}"), (verb, r.stdout)


def test_a_refused_move_prints_the_controllers_reason_and_exits_4(bench):
    assert ctl(bench, "grasp").returncode == 0
    r = ctl(bench, "move", "2")  # 2 m: far past the rail's travel (ctl.travel_max)
    assert r.returncode == 4
    assert "move 2 m refused: REFUSED_TRAVEL, short by" in r.stderr and "s into the plan" in r.stderr
    assert ctl(bench, "status").stdout.startswith("mode HOLD")  # nothing done: still holding
    r = ctl(bench, "idle")  # IDLE from HOLD is not a way to let go
    assert r.returncode == 4 and "WRONG_STATE (the controller is in HOLD)" in r.stderr


# the burst 8 s into the plant's run: well after the grasp has come to HOLD, on a loaded machine too
@pytest.mark.parametrize("bench", [["fault.burst_at=8", "fault.burst_cycles=60"]], indirect=True)
def test_a_payload_in_safe_hold_is_released_by_ctl_release(bench):
    # 60 cycles without inputs, longer than ctl.sensor_timeout: the held payload goes to SAFE_HOLD (held on,
    # never let go by the fault); only the host's RELEASE ends it
    r = ctl(bench, "grasp")
    assert r.returncode == 0 and r.stdout.strip().endswith("mode HOLD"), (r.stdout, r.stderr)
    t0, mode = time.monotonic(), ""
    while time.monotonic() - t0 < 40 and not mode.startswith("mode SAFE_HOLD"):
        mode = ctl(bench, "status").stdout
    assert mode.startswith("mode SAFE_HOLD ("), mode  # INPUT_TIMEOUT, or DRIVE where the drives timed out too
    time.sleep(1.0)
    assert ctl(bench, "status").stdout.startswith("mode SAFE_HOLD")  # it stays there by itself
    r = ctl(bench, "release")
    assert r.returncode == 0 and r.stdout.strip() == "release: taken; mode IDLE", (r.stdout, r.stderr)


def test_plant_wants_a_bus_and_plant_parameters_only():
    r = subprocess.run([str(HIL), "plant"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "--bus hub:HOST:PORT or socketcan:IF" in r.stderr
    r = subprocess.run([str(HIL), "plant", "--bus", "hub:127.0.0.1:9", "--set", "ctl.f_in=3"], capture_output=True,
                       text=True, timeout=30)
    assert r.returncode == 2 and "plant.KEY=VALUE or fault.KEY=VALUE" in r.stderr
    r = subprocess.run([str(HIL), "plant", "--help"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 0 and "SYNC master" in r.stdout


def test_ctl_with_no_controller_says_so_in_one_line(hub):
    r = ctl(f"hub:127.0.0.1:{hub}", "status")
    assert r.returncode == 3 and "no heartbeat" in r.stderr and "Traceback" not in r.stderr
