"""One client cannot freeze the hub for everyone: a client that floods it with
malformed elements and never reads its replies, and 64 idle connections, leave
a lock-step HIL run on the same hub with exactly the figures of a run on a hub
of its own (lock-step runs are deterministic); a slow reader gets whole
elements only (python-can raises on a spliced one), and an idle socket is
closed with a reason once its handshake time is over. Loopback only."""
import re
import socket
import threading
import time

from conftest import run_hil

FRAME = re.compile(rb"< frame [0-9A-F]{3,8} \d+\.\d+ [0-9A-F]* >")


def rawmode(port):
    s = socket.create_connection(("127.0.0.1", port), timeout=5)
    assert s.recv(64) == b"< hi >"
    s.sendall(b"< open can0 >")
    assert s.recv(64) == b"< ok >"
    s.sendall(b"< rawmode >")
    assert s.recv(64) == b"< ok >"
    return s


def test_a_flooding_client_and_64_idle_ones_leave_a_run_on_the_hub_unaffected(tmp_path, hub):
    clean = run_hil(tmp_path, "transport", name="clean")  # on a hub of its own
    assert clean.rc == 0, clean.out
    idle = [socket.create_connection(("127.0.0.1", hub), timeout=5) for _ in range(64)]
    stop = threading.Event()
    flooder = socket.create_connection(("127.0.0.1", hub), timeout=5)
    flooder.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)  # and never reads: its replies pile up

    def flood():
        junk = b"x>" * 4096
        while not stop.is_set():
            try:
                flooder.sendall(junk)
            except OSError:
                return

    th = threading.Thread(target=flood, daemon=True)
    th.start()
    try:
        time.sleep(0.2)
        busy = run_hil(tmp_path, "transport", "--bus", f"hub:127.0.0.1:{hub}", name="busy")
    finally:
        stop.set()
        flooder.close()
        for s in idle:
            s.close()
    assert busy.rc == 0, busy.out
    assert busy.report["figures"] == clean.report["figures"]
    assert busy.report["missed_cycles"] == 0 and busy.report["stale_commands"] == 0


def test_a_slow_reader_gets_whole_elements_only(tmp_path, hub):
    slow = rawmode(hub)
    slow.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    got = bytearray()
    done = threading.Event()

    def read_slowly():
        slow.settimeout(0.5)
        while True:
            try:
                b = slow.recv(97)  # a little, now and then: far slower than a run's 5 000 frames a second
            except socket.timeout:
                if done.is_set():
                    return
                continue
            if not b:
                return
            got.extend(b)
            time.sleep(0.002)

    th = threading.Thread(target=read_slowly, daemon=True)
    th.start()
    r = run_hil(tmp_path, "grasp", "--bus", f"hub:127.0.0.1:{hub}")
    done.set()
    th.join(timeout=30)
    slow.close()
    assert r.rc == 0, r.out
    elements = re.findall(rb"<[^<>]*>", bytes(got))
    assert len(elements) > 100
    assert all(FRAME.fullmatch(e) for e in elements), [e for e in elements if not FRAME.fullmatch(e)][:3]
    # nothing between or after the elements: no piece of one anywhere (the hub drops whole ones only)
    assert b"".join(elements) == bytes(got)


def test_an_idle_socket_is_closed_with_a_reason_after_its_handshake_time(hub):
    s = socket.create_connection(("127.0.0.1", hub), timeout=10)
    assert s.recv(64) == b"< hi >"
    t0 = time.monotonic()
    data = b""
    while True:
        b = s.recv(256)
        if not b:
            break
        data += b
    assert b"< error no rawmode within 3 s: closed >" in data and 2.5 < time.monotonic() - t0 < 6


def test_a_hub_off_loopback_needs_a_token_and_a_token_hub_opens_by_that_name_only():
    """Bound to another address than loopback, anyone who reaches the port could command the controller:
    the hub refuses to start without --token (no socket is bound). With a token (here on loopback, where it is
    optional) a client that opens another bus never reaches rawmode; one that opens the token's does."""
    import subprocess
    from conftest import BUILD
    hub_exe = str(BUILD / "host" / "tandem_hub")
    p = subprocess.run([hub_exe, "--host", "0.0.0.0", "--port", "0"], capture_output=True, text=True, timeout=10)
    assert p.returncode == 2 and "--token" in p.stderr
    # a short token is guessed in seconds (the review: 942 000 guesses/s on loopback)
    p = subprocess.run([hub_exe, "--port", "0", "--token", "bench7"], capture_output=True, text=True, timeout=10)
    assert p.returncode == 2 and "12-63 characters" in p.stderr
    h = subprocess.Popen([hub_exe, "--port", "0", "--token", "bench7-lab-bus"], stdout=subprocess.PIPE, text=True)
    try:
        port = int(re.search(r":(\d+)$", h.stdout.readline().strip()).group(1))
        s = socket.create_connection(("127.0.0.1", port), timeout=5)
        assert s.recv(64) == b"< hi >"
        s.sendall(b"< open can0 >")
        t0 = time.monotonic()
        assert b"error" in s.recv(128)
        s.sendall(b"< open bench7-lab-bus >")  # no second guess on that connection: it is closed a second later
        assert s.recv(128) == b"" and 0.5 < time.monotonic() - t0 < 3
        a = socket.create_connection(("127.0.0.1", port), timeout=5)
        b = socket.create_connection(("127.0.0.1", port), timeout=5)
        for c in (a, b):
            assert c.recv(64) == b"< hi >"
            c.sendall(b"< open bench7-lab-bus >")
            assert c.recv(64) == b"< ok >"
            c.sendall(b"< rawmode >")
            assert c.recv(64) == b"< ok >"
        time.sleep(0.1)  # past the hub's hold after rawmode
        a.sendall(b"< send 123 1 01 >")
        assert FRAME.search(b.recv(256))
    finally:
        h.terminate()
        h.wait(timeout=10)


def test_tandems_own_clients_open_a_token_hub_and_say_the_hubs_reason_when_refused(tmp_path):
    """hub:TOKEN@HOST:PORT: the HIL, the firmware it starts and the Python tools open the bus by its token; a
    wrong one is refused with the hub's own words, not a generic handshake failure."""
    import subprocess
    from conftest import BUILD
    from tandem_tools.bus import open_bus
    h = subprocess.Popen([str(BUILD / "host" / "tandem_hub"), "--port", "0", "--token", "bench7-lab-bus"],
                         stdout=subprocess.PIPE, text=True)
    try:
        port = int(re.search(r":(\d+)$", h.stdout.readline().strip()).group(1))
        r = run_hil(tmp_path, "grasp", "--bus", f"hub:bench7-lab-bus@127.0.0.1:{port}")
        assert r.rc == 0, r.out
        bad = run_hil(tmp_path, "grasp", "--bus", f"hub:guess-guess-1@127.0.0.1:{port}", name="bad")
        assert bad.rc == 3 and "refused: this bus opens by its token only" in bad.out, bad.out
        import can
        a, b = open_bus(f"hub:bench7-lab-bus@127.0.0.1:{port}"), open_bus(f"hub:bench7-lab-bus@127.0.0.1:{port}")
        try:
            time.sleep(0.1)
            a.send(can.Message(arbitration_id=0x123, data=b"\x01", is_extended_id=False))
            m = b.recv(timeout=5)
            assert m is not None and m.arbitration_id == 0x123
        finally:
            a.shutdown()
            b.shutdown()
    finally:
        h.terminate()
        h.wait(timeout=10)


def test_clients_that_stop_reading_lose_their_slots_and_a_full_hub_says_why(tmp_path, hub):
    """128 clients in rawmode that never read hold every slot: a new client is told the hub is full (the HIL
    says so in its one line). Once frames flow their queues fill; 3 s later they are closed, and a run on the
    same hub passes."""
    silent = []
    for _ in range(128):
        s = rawmode(hub)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        silent.append(s)
    try:
        full = run_hil(tmp_path, "grasp", "--bus", f"hub:127.0.0.1:{hub}", name="full")
        assert full.rc == 3 and "serves 128 clients at most" in full.out, full.out
        # one more slot would be needed for a writer: one silent client leaves and writes instead
        silent.pop().close()
        time.sleep(0.2)
        w = rawmode(hub)
        line = b"< send 123 8 01 02 03 04 05 06 07 08 >"
        for _ in range(40):  # 40 000 frames of 45 bytes: more than the socket's 1 MiB and the hub's 256 KiB
            w.sendall(line * 1000)
            time.sleep(0.02)
        time.sleep(3.5)
        w.sendall(line)  # the hub looks at its clients again after this
        time.sleep(0.3)
        w.close()
        r = run_hil(tmp_path, "grasp", "--bus", f"hub:127.0.0.1:{hub}", name="after")
        assert r.rc == 0, r.out
    finally:
        for s in silent:
            s.close()


def test_the_firmware_a_run_forks_holds_none_of_the_hubs_listening_sockets(tmp_path):
    """The HIL's own hub listens in the HIL's process; the controller it forks must not inherit that socket
    (it would keep the port bound after the HIL is gone)."""
    import os
    import subprocess
    from conftest import BUILD, SCENARIOS
    hil = subprocess.Popen([str(BUILD / "hil" / "tandem_hil"), "run", str(SCENARIOS / "grasp.scn"), "--realtime",
                            "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        kids = []
        for _ in range(50):
            time.sleep(0.1)
            kids = [int(c) for t in os.listdir(f"/proc/{hil.pid}/task")
                    for c in open(f"/proc/{hil.pid}/task/{t}/children").read().split()]
            if kids:
                break
        assert kids, "the run started no firmware process"
        listening = set()
        for table in ("/proc/net/tcp", "/proc/net/tcp6"):
            if os.path.exists(table):
                for row in open(table).read().splitlines()[1:]:
                    cols = row.split()
                    if cols[3] == "0A":  # LISTEN
                        listening.add(cols[9])
        mine = {os.readlink(f"/proc/{hil.pid}/fd/{fd}") for fd in os.listdir(f"/proc/{hil.pid}/fd")}
        assert any(m == f"socket:[{i}]" for m in mine for i in listening), "the HIL's hub is not listening"
        for k in kids:
            held = {os.readlink(f"/proc/{k}/fd/{fd}") for fd in os.listdir(f"/proc/{k}/fd")}
            assert not {f"socket:[{i}]" for i in listening} & held, (k, held)
    finally:
        hil.terminate()
        hil.wait(timeout=20)
