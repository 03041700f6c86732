"""The bus's faults injected into lock-step runs (fault.* of params.csv, each a
logged TANDEM_EVENT of kind "inject" with its time), judged from the outside:
the plant's truth and the controller's heartbeat on the bus. The bounds come
from the design: a lost input is ridden through by the observers' prediction
for up to ctl.sensor_timeout = 5 cycles (docs/control-law.md), one more is
INPUT_TIMEOUT and SAFE_HOLD; a stale frame is never taken (docs/protocol.md:
inputs carry their SYNC's counter); a frame corrupted on the wire fails every
receiver's CRC and CAN sends it again."""
import pytest

from conftest import run_hil
from tandem_tools import lcmlog

HB_CTRL, SAFE_HOLD, INPUT_TIMEOUT = 0x701, 8, 3


def injected(log):
    msgs, _ = lcmlog.read(log)
    return [e for e in msgs.get("TANDEM_EVENT", []) if e.kind == "inject"], msgs


def heartbeats(msgs):
    return [(f.utime, f.data[0], f.data[1]) for f in msgs["TANDEM_CAN"] if f.id == HB_CTRL and f.dir == 1]


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    r = run_hil(tmp_path_factory.mktemp("clean"), "transport", "--bus", "inproc")
    assert r.rc == 0, r.out
    return r


@pytest.mark.parametrize("fault,rate,words,per_cycle", [
    ("fault.loss_rate", 0.01, "lost", 4),            # every cyclic frame type: feedback, sensors, the command
    ("fault.repeat_rate", 0.05, "repeated", 3),      # a stale copy of last cycle's input instead of this one's
    ("fault.corrupt_rate", 0.01, "corrupted", 4),    # CRC error, error frame, sent again
    ("fault.delay_rate", 0.01, "delayed", 3),        # past the cycle's deadline: stale when it comes
    ("fault.reorder_rate", 0.2, "reverse order", 1),  # a cycle's inputs in another order
])
def test_random_bus_faults_are_logged_ridden_through_and_move_no_arm(clean, tmp_path, fault, rate, words, per_cycle):
    r = run_hil(tmp_path, "transport", "--bus", "inproc", "--set", f"{fault}={rate}")
    assert r.rc == 0 and not r.report["payload_dropped"], r.out
    ev, msgs = injected(r.log)
    # as many as the rate draws on the frames it applies to (the inputs DRIVE1_FB, DRIVE2_FB, SENSORS, and for
    # loss and corruption DRIVE_CMD; per cycle for a reordering): within 4 sigma of the binomial count
    n = sum(words in e.text for e in ev)
    mean = rate * per_cycle * r.report["cycles"]
    assert abs(n - mean) < 4 * (mean * (1 - rate)) ** 0.5 + 1, (n, mean)
    assert all(0 <= e.utime <= 1000 * r.report["cycles"] for e in ev)  # each with its time in the run
    # the loop as without them: tracking within twice the fault-free error, the squeeze kept, no fault
    f, f0 = r.report["figures"], clean.report["figures"]
    assert f["max_tracking_error_m"] <= 2 * f0["max_tracking_error_m"], (f, f0)
    assert all(state != SAFE_HOLD for _, state, _ in heartbeats(msgs))


def test_a_burst_of_5_lost_cycles_is_ridden_through(clean, tmp_path):
    # every input of the controller lost for 5 cycles in the middle of the move
    r = run_hil(tmp_path, "transport", "--bus", "inproc", "--set", "fault.burst_at=1.5", "--set",
                "fault.burst_cycles=5")
    assert r.rc == 0, r.out
    ev, msgs = injected(r.log)
    assert sum("lost" in e.text for e in ev) == 3 * 5
    assert all(state != SAFE_HOLD for _, state, _ in heartbeats(msgs))
    assert r.report["figures"]["max_tracking_error_m"] <= 2 * clean.report["figures"]["max_tracking_error_m"]


@pytest.mark.parametrize("loss_id", [400, 385, 386])
def test_a_sustained_loss_of_one_input_is_safe_hold_in_the_stated_cycles_and_the_payload_kept(tmp_path, loss_id):
    # 1000 cycles of SENSORS (or one drive's feedback) lost from 1.5 s on: 5 ridden through, the 6th faults
    r = run_hil(tmp_path, "transport", "--bus", "inproc", "--set", "fault.burst_at=1.5", "--set",
                "fault.burst_cycles=1000", "--set", f"fault.loss_id={loss_id}")
    assert not r.report["payload_dropped"], r.out
    _, msgs = injected(r.log)
    safe = [(t, fault) for t, state, fault in heartbeats(msgs) if state == SAFE_HOLD]
    assert safe and safe[0][1] == INPUT_TIMEOUT, safe[:1]
    # the heartbeat goes out on the change: SAFE_HOLD in the 6th cycle without the input (cycles 1500-1505:
    # the 6th is cycle 1505, its frames logged at 1.505 s)
    assert safe[0][0] == 1_505_000, safe[0][0]


def test_the_same_seed_injects_the_same_faults_and_another_seed_others(tmp_path):
    faults = ("--bus", "inproc", "--set", "fault.loss_rate=0.02", "--set", "fault.repeat_rate=0.02")
    a = run_hil(tmp_path, "grasp", "--seed", "7", *faults, name="a")
    b = run_hil(tmp_path, "grasp", "--seed", "7", *faults, name="b")
    c = run_hil(tmp_path, "grasp", "--seed", "8", *faults, name="c")
    assert a.log.read_bytes() == b.log.read_bytes()
    ev_a, ev_c = injected(a.log)[0], injected(c.log)[0]
    assert len(ev_a) > 50 and [(e.utime, e.text) for e in ev_a] != [(e.utime, e.text) for e in ev_c]


def test_a_drive_that_reports_a_fault_is_safe_hold_at_once_with_the_payload_kept(tmp_path):
    r = run_hil(tmp_path, "transport", "--bus", "inproc", "--set", "fault.drive_fault_at=1.5")
    assert not r.report["payload_dropped"], r.out
    _, msgs = injected(r.log)
    safe = [(t, fault) for t, state, fault in heartbeats(msgs) if state == SAFE_HOLD]
    assert safe and safe[0][1] == 4, safe[:1]  # DRIVE (tandem.dbc's fault table)
    assert 1.5e6 <= safe[0][0] <= 1.5e6 + 2e3, safe[0][0]  # the cycle it came, or the next


def test_extra_sensor_noise_is_ridden_through(clean, tmp_path):
    # 5 um on each deflection and the payload position (the sensors' own is plant.noise)
    r = run_hil(tmp_path, "transport", "--bus", "inproc", "--set", "fault.sensor_noise=5e-6")
    assert r.rc == 0 and not r.report["payload_dropped"], r.out
