"""Put an image on a board through its bootloader (UDS over CAN).

Put a controller image on a board over the CAN bus it sits on, through its
bootloader (UDS over ISO-TP, docs/bootloader.md).

IMAGE: the application's .bin (or .elf / .hex, converted with objcopy), linked
for the application region (./tandem build --target g474). What it does,
saying each step:
  1. reads the controller's heartbeat: a controller that is not IDLE (holding
     a payload, moving, in a fault) is not flashed and nothing is sent;
  2. backs up the controller's parameters (HOST_CMD PARAM_READ) to FILE
     (default params-backup-TIME.csv here);
  3. asks for the programming session (the node hands over to its
     bootloader), erases, downloads the image in blocks with a progress bar,
     retrying a block whose answer was lost, and has the bootloader check the
     image's CRC-32 as read back from flash: only then is it marked bootable;
  4. resets the target and waits for the new controller's heartbeat;
  5. writes the backed-up parameters back and reads each one back.
A target already in its bootloader (no heartbeat, but a bootloader answers)
is flashed without steps 2 and 5. Exit: 0 flashed, verified and booted; 1
failed (the target stays in its bootloader, ready for another try); 2 bad
input; 3 nothing answers; 4 refused: the controller is busy (nothing written).

--inject is for the tests: flip-bit:N sends the image with bit N inverted
(the CRC of the true image), stop-after-blocks:N stops as if the link died.
"""
import os
import re
import signal
import sys
import time
import zlib

from tandem_tools import bus as canbus
from tandem_tools import cli, exits
from tandem_tools import controller as ctlbus
from tandem_tools import key as buskey
from tandem_tools.flash_image import layout, load_image

UDS = {n: ctlbus.DB.get_message_by_name(n).frame_id for n in ("UDS_REQUEST", "UDS_RESPONSE")}


class Counted:
    """counts every frame both ways on a python-can bus (with its DLC), as
    ISO-TP sends and takes them: the bus's own send and recv, wrapped"""

    def __init__(self, bus):
        self.bus, self.sent, self.received = bus, [], []
        send, recv = bus.send, bus.recv

        def counted_send(msg, timeout=None):
            self.sent.append(len(msg.data))
            send(msg, timeout)

        def counted_recv(timeout=None):
            m = recv(timeout)
            if m is not None and m.arbitration_id == UDS["UDS_RESPONSE"]:
                self.received.append(len(m.data))
            return m
        bus.send, bus.recv = counted_send, counted_recv


LAST = {"said": ""}
T0 = [0.0]  # when the flash began: --deadline counts from it
BLOCK = (512, 56, 8)  # bytes: the first block, the least; doubled after this many went through at once


class Deadline(Exception):
    """--deadline passed, wherever the flash was (raised by the timer's signal)"""


def on_deadline(signum, frame):
    raise Deadline()


def say(msg):
    LAST["said"] = msg
    print(f"flash: {msg}", file=sys.stderr, flush=True)


def progress(done, total, t0, last):
    pct = int(100 * done / total)
    rate = done / max(time.monotonic() - t0, 1e-6) / 1024
    if sys.stderr.isatty():
        bar = "#" * (pct // 4)
        print(f"\r  [{bar:<25}] {pct:3d} % {done / 1024:.1f}/{total / 1024:.1f} KiB {rate:.1f} KiB/s",
              end="" if done < total else "\n", file=sys.stderr, flush=True)
    elif pct // 10 > last or done == total:
        say(f"  {pct} % ({done} of {total} bytes, {rate:.1f} KiB/s)")
        return pct // 10
    return last


def backup(url, path, host_node, key=None):
    """the controller's parameters read and written to path (synced: a backup is what a restore needs)"""
    sch = ctlbus.schema()
    ctl = ctlbus.Controller(url, host_node=host_node, key=key, who="flash")
    try:
        vals = {}
        for name, (idx, row) in sch.items():
            v = ctl.read(idx)
            if v is None:
                raise ConnectionError(f"no answer reading {name} for the backup; nothing was written")
            vals[name] = v.normalize()
    finally:
        ctl.close()
    lines = ["name,unit,default,min,max,description"] + [
        f"{n},{sch[n][1]['unit']},{v:f},{sch[n][1]['min']},{sch[n][1]['max']},backed up before flashing"
        for n, v in vals.items()]
    try:
        with open(path, "w") as f:
            f.write("\n".join(lines) + "\n")
            f.flush()
            os.fsync(f.fileno())
    except OSError as e:
        raise ConnectionError(f"cannot write the backup '{path}' ({e.strerror}); nothing was sent to the bootloader")
    return vals


def restore(url, vals, host_node, key=None):
    """write back what differs from what the new controller started with; each read back"""
    from decimal import Decimal
    sch = ctlbus.schema()
    ctl = ctlbus.Controller(url, host_node=host_node, key=key, who="flash")
    written = 0
    try:
        for name, v in vals.items():
            idx = sch[name][0]
            if ctl.read(idx) == v or name == "ctl.host_node":
                continue  # (who may command comes with the new controller's start, never over the bus)
            m, e = ctlbus.decimal_parts(f"{v:f}")
            r = ctl.request(ctlbus.opcode("PARAM_WRITE"), idx, m, e)
            if r is None or ctl.read(idx) != Decimal(m).scaleb(e):
                return None, name
            written += 1
    finally:
        ctl.close()
    return written, None


def heartbeat(url, wait_s, host_node, key=None):
    ctl = ctlbus.Controller(url, host_node=host_node, key=key, who="flash")
    try:
        return ctl.mode(wait_s)
    finally:
        ctl.close()


def flash(a, data, lay):
    from tandem_tools.uds_flash import Lost, Refused, Session, kernel_isotp
    res = {"image": a.image, "bytes": len(data), "crc32": f"0x{zlib.crc32(data):08X}", "retries": 0}
    say(f"{a.image}: {len(data)} bytes, CRC-32 0x{zlib.crc32(data):08X}, for 0x{lay['app_start']:08X}")
    try:
        mode = heartbeat(a.bus, ctlbus.HB_WAIT_S, a.host_node, a.key)
    except (ConnectionError, OSError) as e:
        say(f"cannot open the bus {a.bus}: {e}" if not isinstance(e, ConnectionError) else str(e))
        if a.bus.startswith("socketcan:") and getattr(e, "errno", None) == 97:
            say("this kernel has no SocketCAN: use a hub (--bus hub:HOST:PORT) or ./tandem vcan-vm")
        return exits.BROKE, res
    vals = None
    if mode is not None and mode != "IDLE":
        say(f"the controller is in {mode}: it is holding, moving or faulted, and flashing would take its drives "
            "away; bring it to IDLE first. Nothing was sent.")
        return exits.REFUSED, dict(res, refused=mode)
    # on SocketCAN the kernel's ISO-TP where it has one; else ISO-TP in Python on python-can, counting frames
    kernel = a.bus.split(":", 1)[1] if a.bus.startswith("socketcan:") and kernel_isotp() else None
    bus = None if kernel else Counted(canbus.open_bus(a.bus))
    s = Session(bus and bus.bus, UDS["UDS_REQUEST"], UDS["UDS_RESPONSE"], a.timeout, kernel_iface=kernel,
                retries=a.retries, deadline_s=max(1.0, a.deadline - (time.monotonic() - T0[0])))
    res["transport"] = s.transport
    data_sent = data
    if a.inject.startswith("flip-bit:"):
        bit = int(a.inject.split(":")[1]) % (8 * len(data))
        data_sent = bytearray(data)
        data_sent[bit // 8] ^= 1 << (bit % 8)
    stop_after = int(a.inject.split(":")[1]) if a.inject.startswith("stop-after-blocks:") else None
    try:
        who = s.who()
        if who is None:
            say("nothing answers: no controller heartbeat and no UDS server on the bus")
            return exits.BROKE, res
        say(f"the target: the {who}" + (f", {mode}" if mode else ""))
        if who.startswith("application") and not a.no_restore:
            path = a.backup or time.strftime("params-backup-%Y%m%d-%H%M%S.csv")
            try:
                vals = backup(a.bus, path, a.host_node, a.key)
            except ConnectionError as e:
                say(str(e))
                return exits.BROKE, res
            say(f"its {len(vals)} parameters are backed up in {path}")
            res["backup"] = path
        t0 = time.monotonic()
        s.programming_session()
        say("programming session: the bootloader answers")
        if s.unlock(buskey.load(a.key, "flash")):  # where the board holds a bus key, only its holder
            say("SecurityAccess: unlocked with the bus key")
        s.erase(lay["app_start"], len(data))
        say(f"erased {len(data)} bytes from 0x{lay['app_start']:08X} (and the descriptor)")
        most = (s.download(lay["app_start"], len(data)) - 2) // 8 * 8  # the flash takes double words
        block, at, seq, last, clean = min(most, BLOCK[0]), 0, 1, -1, 0
        while at < len(data):
            if stop_after is not None and seq > stop_after:
                say(f"stopped after {stop_after} blocks (--inject): the target stays in its bootloader")
                return exits.FAILED, res
            chunk = bytes(data_sent[at:at + block])
            resent = s.transfer(seq, chunk)  # sent again as it was: the bootloader may hold it already
            res["retries"] += resent
            at, seq = at + len(chunk), seq + 1
            last = progress(at, len(data), t0, last)
            # the next block: half as long for each time this one was sent again, twice as long after eight
            # that went through at once (where one frame in 1/p is lost, a block of f frames goes through with
            # (1 - p)^f: long blocks on a clean bus, short ones on a noisy bus)
            clean = 0 if resent else clean + 1
            if resent:
                block = max(BLOCK[1], (block >> resent) // 8 * 8)
            elif clean % BLOCK[2] == 0:
                block = min(most, 2 * block)
            res["smallest_block"] = min(res.get("smallest_block", block), block)
        s.exit_transfer()
        checked = s.check_crc(zlib.crc32(data))
        if checked is None:
            say("the CRC check's answer was lost and, asked again, the bootloader has nothing left to check: "
                "the first check committed the image (the reset shows it)")
        elif not checked:
            say("the image read back from flash does not match its CRC: not bootable; the target stays in its "
                "bootloader, flash again")
            return exits.FAILED, res
        t_dl = time.monotonic() - t0
        res.update(seconds=t_dl, rate_bytes_per_s=len(data) / t_dl)
        if not kernel:
            res.update(frames_sent=len(bus.sent),
                       frames_received=len(bus.received),
                       dlc_sent={n: bus.sent.count(n) for n in sorted(set(bus.sent))},
                       dlc_received={n: bus.received.count(n) for n in sorted(set(bus.received))})
        frames = (f", {len(bus.sent)} frames out and {len(bus.received)} in" if not kernel else "")
        res["requests_resent"] = s.resent
        say(f"verified: the bootloader read back CRC-32 {res['crc32']}; {len(data) / t_dl / 1024:.1f} KiB/s over "
            f"{s.transport}{frames}, {res['retries']} blocks sent again" +
            (f" ({s.resent} requests in all)" if s.resent > res["retries"] else ""))
        s.reset()
        t1, who = time.monotonic(), None
        while time.monotonic() - t1 < 5.0 and not (who or "").startswith("application"):
            who = s.who()
            time.sleep(0.1)
        res["after_reset"] = who
    except Refused as e:
        say(f"refused: {e}; the target stays in its bootloader" if "session" not in str(e)
            else f"refused: {e}: the controller would not hand over (not IDLE?); nothing was written")
        return (exits.REFUSED if "session" in str(e) else exits.FAILED), res
    except Lost as e:
        say(f"{e}: the target is in its bootloader or gone; flash again")
        return exits.FAILED, res
    except (Deadline, KeyboardInterrupt):
        raise
    except Exception as e:  # the transport's own failures (udsoncan, can-isotp, the bus): one line, not a trace
        say(f"stopped by the transport ({type(e).__name__}: {e}); the target is in its bootloader or gone; "
            "flash again")
        return exits.FAILED, res
    finally:
        s.close()
        if bus:
            bus.bus.shutdown()
    if not (res["after_reset"] or "").startswith("application"):
        say(f"the image is on the target and checked, but after the reset the {res['after_reset'] or 'nobody'} "
            "answers, not the application")
        return exits.FAILED, res
    mode = heartbeat(a.bus, ctlbus.HB_WAIT_S, a.host_node, a.key)
    say(f"booted: the {res['after_reset']} answers" + (f"; its heartbeat says {mode}" if mode else
                                                        " (no heartbeat: nothing drives its cycles)"))
    res["booted"] = mode or "no heartbeat"
    if vals:
        written, bad = restore(a.bus, vals, a.host_node, a.key)
        if bad:
            say(f"the parameter {bad} did not read back as written; the backup is in {res['backup']}")
            return exits.FAILED, res
        say(f"parameters restored: {written} written and read back (the rest were already so)")
        res["restored"] = written
    return exits.OK, res


def run(a):
    ctlbus.check_host_node(a.host_node)
    if a.timeout <= 0:
        raise SystemExit(f"flash: --timeout must be positive, got {a.timeout:g}")
    if a.retries < 0:
        raise SystemExit(f"flash: --retries must be 0 or more, got {a.retries}")
    if a.inject and not re.fullmatch(r"(flip-bit|stop-after-blocks):\d+", a.inject):
        raise SystemExit(f"flash: --inject is flip-bit:N or stop-after-blocks:N, not '{a.inject}'")
    if not 0 < a.deadline < 86400:
        raise SystemExit(f"flash: --deadline must be a positive number of seconds (under a day), got {a.deadline:g}")
    cli.writable(a.json, "--json")
    cli.writable(a.backup, "--backup")
    lay = layout()
    data = load_image(a.image, lay)
    T0[0] = time.monotonic()
    signal.signal(signal.SIGALRM, on_deadline)
    signal.setitimer(signal.ITIMER_REAL, a.deadline)
    try:
        rc, res = flash(a, data, lay)
    except Deadline:
        say(f"the deadline of {a.deadline:g} s passed (the step then: {LAST['said'] or 'none'}); the target is in "
            "its bootloader or as it was: flash again")
        rc, res = exits.FAILED, {"image": a.image, "bytes": len(data), "deadline_passed": True}
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
    res["rc"] = rc
    res["took_s"] = round(time.monotonic() - T0[0], 3)  # from where --deadline counts: the deadline it kept
    if rc:
        res["message"] = LAST["said"]
    if a.json:
        try:
            cli.write_json(a.json, res, "flash")
        except SystemExit as e:
            raise SystemExit(f"{e}; the flash itself {'succeeded: the board is flashed and booted' if rc == 0 else 'failed'}")
    return rc


def add_parser(sub):
    p = cli.add_parser(sub, "flash", __doc__)
    p.add_argument("image", help="the application image: .bin, .elf or .hex")
    canbus.add_bus(p)
    p.add_argument("--backup", metavar="FILE", help="where the parameters go before flashing "
                   "(default params-backup-TIME.csv)")
    p.add_argument("--no-restore", action="store_true", help="neither back up nor restore the parameters")
    cli.add_json(p, "what was done and measured")
    ctlbus.add_host_node(p, "parameter requests")
    p.add_argument("--timeout", type=float, default=2.0, help="seconds to wait for each answer (2)")
    p.add_argument("--retries", type=int, default=3, help="times a request (a block, the erase, ...) is sent again "
                   "when its answer is lost, waiting 0.05 s, then twice as long each time up to 1 s (3)")
    p.add_argument("--deadline", type=float, default=300.0, help="seconds the whole flash may take, from the first "
                   "frame to the parameters restored: then it stops, saying where (300)")
    p.add_argument("--inject", default="", help="a fault, for the tests: flip-bit:N or stop-after-blocks:N")
    p.set_defaults(func=run)
