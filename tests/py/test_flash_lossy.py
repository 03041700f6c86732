"""./tandem flash over a bus that loses frames, with the machine busy beside it.

The bootloader process loses a fixed share of the frames both ways (tandem_boot --loss N: N in 1000,
from a fixed generator, so the same frames every run): a lost request frame leaves its request
unanswered, a lost answer the same. Two CPU-bound processes stand for the load the VM suite puts on
a 2-core machine (qemu keeps both cores busy). The tool either completes, having sent again what was
lost, or fails in one line, within its --deadline, never with a traceback or a hang."""
import subprocess
import sys
import time

import pytest

from flashcheck import committed
from test_flash import flash, image, image_file, target  # noqa: F401 (fixtures)


@pytest.fixture
def busy():
    """two processes that keep the CPUs busy while the test runs"""
    burners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    yield
    for b in burners:
        b.kill()
        b.wait(timeout=10)


def failure_lines(stderr):
    return [line for line in stderr.splitlines() if line.strip() and not line.startswith("flash:")]


def test_a_bus_losing_one_frame_in_two_hundred_under_load_still_flashes_and_boots(target, image, busy):
    target.power_on("--loss", "5")
    img = image_file(target, image)
    t0 = time.monotonic()
    p, r = flash(target, img, "--timeout", "0.5", "--retries", "8", "--deadline", "240", timeout=300)
    took = time.monotonic() - t0
    assert p.returncode == 0, p.stderr
    assert "Traceback" not in p.stderr and not failure_lines(p.stderr), p.stderr
    assert committed(target.contents(), image) and r["after_reset"] == "application CTLX"
    # some 5 000 frames out and 500 in: 0.5 % of them lost is about two dozen requests unanswered, each sent
    # again; the blocks shorten on the lost ones (a block of 4 KiB, 585 frames, would go through once in 19)
    assert r["requests_resent"] >= 5 and r["smallest_block"] < 512, r
    assert took < 240 + 10


@pytest.mark.parametrize("loss, deadline", [(400, 20), (1000, 8)])
def test_a_bus_that_loses_most_frames_fails_in_one_line_within_the_deadline(target, image, busy, loss, deadline):
    # 40 % lost: a request of more than a frame almost never gets through whole; 100 %: nobody answers
    target.power_on("--loss", str(loss))
    img = image_file(target, image)
    t0 = time.monotonic()
    p, r = flash(target, img, "--timeout", "0.5", "--deadline", str(deadline), timeout=deadline + 60)
    took = time.monotonic() - t0
    assert p.returncode in (1, 3), p.stderr
    assert "Traceback" not in p.stderr and not failure_lines(p.stderr), p.stderr
    last = p.stderr.strip().splitlines()[-1]
    assert any(w in last for w in ("no answer", "deadline", "nothing answers")), last
    assert r is not None and r["rc"] == p.returncode and r["message"] in last
    # stopped at its deadline: the interpreter's start and the image's checks come on top (a few seconds on
    # a busy machine)
    assert took < deadline + 15, took
