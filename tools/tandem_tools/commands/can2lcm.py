"""A board's CAN traffic as Tandem LCM (live, or a capture into a log).

A board's CAN traffic as Tandem LCM messages, so that a bench run gives the
logs and plots a HIL run gives.

Live from a bus (hub:HOST:PORT, socketcan:IF) until Ctrl-C (or --duration),
or from a capture (candump -l, .asc, .blf, .csv, a Tandem log's TANDEM_CAN).
Channels written:
  TANDEM_CAN    every frame (tandem.can_frame_t; dir 1 where the DBC names the
                controller as its sender)
  TANDEM_BUS    one message per control cycle (tandem.bus_cycle_t; a command
                that comes after the next SYNC goes with the cycle its alive
                field names, so each is written one SYNC late): the
                sensors' and drives' reports after each SYNC, the controller's
                DRIVE_CMD in reply, its latest TELEMETRY and heartbeat; scaled
                as the DBC says, the encoders also in metres
  TANDEM_EVENT  the controller's mode and fault changes (from HB_CTRL)
Times are the bus's, from the first frame, in us. Without --log the messages
are published live on LCM (--lcm-url, else LCM's default). Exit: 0 done;
2 bad input (a capture is converted as far as it can be read, then its damage
in one line); 3 the bus failed.
"""
import signal
import sys
import time

from tandem_tools import bus as canbus
from tandem_tools import canlog, cli, exits, lcmlog, paramcsv

FEEDBACK = {"DRIVE1_FB": 1, "DRIVE2_FB": 2}
SEEN = {"DRIVE1_FB": 1, "DRIVE2_FB": 2, "SENSORS": 4, "DRIVE_CMD": 8}


class Converter:
    """frames in, (channel, utime, message) out; one cycle is complete when the next SYNC comes (or at the end)"""

    def __init__(self, m_per_count):
        self.db = canlog.dbc()
        self.types = lcmlog.decoders()
        self.m_per_count = m_per_count
        self.t0 = None
        self.cycle = self.prev = None
        self.mode, self.fault = -1, -1
        self.tel = (0.0, 0.0, 0.0)
        self.frames = self.cycles = 0
        self.names = {(m.frame_id, s.name): s.choices for m in self.db.messages for s in m.signals if s.choices}
        self.ctrl_ids = {m.frame_id for m in self.db.messages if "CTRL" in m.senders}

    def feed(self, msg):
        if self.t0 is None:
            self.t0 = msg.timestamp
        utime = round((msg.timestamp - self.t0) * 1e6)
        out = []
        if msg.is_error_frame:  # the bus's own signalling, not traffic: neither logged nor decoded (as live)
            return out
        fr = self.types["TANDEM_CAN"]()
        fr.utime, fr.id, fr.dlc = utime, msg.arbitration_id, min(len(msg.data), 8)
        fr.data = bytes(msg.data[:8]).ljust(8, b"\0")
        fr.dir = 1 if msg.arbitration_id in self.ctrl_ids else 0
        out.append(("TANDEM_CAN", utime, fr))
        self.frames += 1
        if msg.is_extended_id or msg.is_remote_frame:  # none of Tandem's (its ids are standard): raw only
            return out
        try:
            m = self.db.get_message_by_frame_id(msg.arbitration_id)
            sig = m.decode(bytes(msg.data), decode_choices=False)
        except Exception:  # a frame of no message the DBC knows, or of the wrong length: raw only
            return out
        name = m.name
        if name == "SYNC":
            # the cycle before last is complete; the last one stays open for a command that comes late
            out += self.emit(self.prev, utime)
            self.prev = self.close(self.cycle)
            self.cycle = None
            c = self.types["TANDEM_BUS"]()
            c.utime, c.counter, c.mode, c.fault = utime, sig["counter"], self.mode, self.fault
            self.cycle = c
        elif name == "TELEMETRY":
            self.tel = (sig["payload_err"], sig["f1"], sig["f2"])
        elif name == "HB_CTRL":
            for field, kind in (("state", "mode"), ("fault", "fault")):
                v = sig[field]
                if v != (self.mode if kind == "mode" else self.fault):
                    label = self.names.get((m.frame_id, field), {}).get(v, v)
                    if kind == "mode" or v != 0 or self.fault > 0:
                        ev = self.types["TANDEM_EVENT"]()
                        ev.utime, ev.kind = utime, kind
                        ev.text = f"controller mode {label}" if kind == "mode" else f"controller fault {label}"
                        out.append(("TANDEM_EVENT", utime, ev))
                    if kind == "mode":
                        self.mode = v
                    else:
                        self.fault = v
        if self.cycle is not None and name in SEEN:
            late = (name == "DRIVE_CMD" and self.prev is not None and sig["alive"] != self.cycle.counter & 0xF
                    and sig["alive"] == self.prev.counter & 0xF and not self.prev.seen & SEEN[name])
            # a command answers the SYNC its alive field names (DBC): one that comes after the next SYNC
            # (a controller late, a real-time host) goes with its own cycle, as the HIL's log has it
            self.fill(self.prev if late else self.cycle, name, sig)
        return out

    def fill(self, c, name, sig):
        c.seen |= SEEN[name]
        if name in FEEDBACK:
            k = FEEDBACK[name]
            setattr(c, f"enc{k}", int(sig["enc_counts"]))
            setattr(c, f"x{k}", sig["enc_counts"] * self.m_per_count)
            setattr(c, f"v{k}", sig["velocity"])
            setattr(c, f"i{k}", sig["current"])
            setattr(c, f"drive_flags{k}", sig["enabled"] | sig["timeout"] << 1 | sig["limited"] << 2 | sig["fault"] << 3)
        elif name == "SENSORS":
            c.defl1, c.defl2, c.payload_pos = sig["defl1"], sig["defl2"], sig["payload_pos"]
            c.sensor_flags = sig["payload_present"] | sig["defl_ok"] << 1 | sig["pos_ok"] << 2
        else:  # DRIVE_CMD
            c.cmd_i1, c.cmd_i2 = sig["current1"], sig["current2"]
            c.cmd_enable, c.cmd_mode = sig["enable1"] | sig["enable2"] << 1, sig["mode"]

    def close(self, c):
        if c is not None:
            c.payload_err, c.f1, c.f2 = self.tel
            c.mode, c.fault = self.mode, self.fault  # as the heartbeat last said, by the cycle's end
        return c

    def emit(self, c, utime):
        if c is None:
            return []
        self.cycles += 1
        return [("TANDEM_BUS", max(utime, c.utime), c)]

    def flush(self):
        """the open cycles, at the end"""
        prev, c = self.prev, self.close(self.cycle)
        self.prev = self.cycle = None
        out = self.emit(prev, prev.utime if prev else 0)
        return out + self.emit(c, c.utime if c else 0)


class WriteFailed(Exception):
    pass


class Sink:
    """an LCM log, or live LCM"""

    def __init__(self, log, url):
        import lcm
        self.log = self.lc = None
        if log:
            try:
                with open(log, "ab") as f:  # what lcm.EventLog finds only at its first write (/dev/full):
                    f.write(b"\0")       # now, before any frame is taken (the log below starts it afresh)
                    f.flush()
                self.log = lcm.EventLog(log, "w", overwrite=True)
            except (IOError, OSError) as e:
                raise SystemExit(f"can2lcm: cannot write '{log}': {getattr(e, 'strerror', None) or e}")
        else:
            try:
                self.lc = lcm.LCM(url) if url else lcm.LCM()
            except RuntimeError as e:
                raise SystemExit(f"can2lcm: cannot open LCM{' at ' + url if url else ''}: {e}")

    def put(self, items):
        try:
            for ch, utime, m in items:
                if self.log:
                    self.log.write_event(utime, ch, m.encode())
                else:
                    self.lc.publish(ch, m.encode())
        except OSError as e:  # the disk filled, the file went away
            raise WriteFailed(f"can2lcm: writing the log failed: {e.strerror or e}")

    def close(self):
        if self.log:
            self.log.close()


def m_per_count(path):
    try:
        return (paramcsv.defaults(path) if path else paramcsv.defaults())["model.enc_m_per_count"]
    except (OSError, KeyError, ValueError) as e:
        raise SystemExit(f"can2lcm: '{path}' gives no model.enc_m_per_count: {e}")


def live(a, conv, sink):
    import can
    try:
        bus = canbus.open_bus(a.bus)
    except (ConnectionError, OSError, can.CanError) as e:  # the bus failed: 3, in one line
        raise ConnectionError(f"can2lcm: cannot open {a.bus}: {e}")
    stop = []
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, lambda *_: stop.append(1))
    t_end = time.monotonic() + a.duration if a.duration else None
    t_say = time.monotonic() + 5
    print(f"can2lcm: listening on {a.bus} (Ctrl-C ends)", file=sys.stderr)
    try:
        while not stop and (t_end is None or time.monotonic() < t_end):
            msg = bus.recv(0.2)
            if msg is not None and not msg.is_error_frame:
                sink.put(conv.feed(msg))
            if time.monotonic() > t_say and not a.quiet:
                print(f"can2lcm: {conv.frames} frames, {conv.cycles} cycles", file=sys.stderr)
                t_say += 5
    except WriteFailed:
        raise
    except Exception as e:  # the bus went away under us
        sink.put(conv.flush())
        sink.close()
        print(f"can2lcm: the bus failed after {conv.frames} frames: {type(e).__name__}: {e}", file=sys.stderr)
        return exits.BROKE
    finally:
        bus.shutdown()
    sink.put(conv.flush())
    return 0


def run(a):
    if a.capture and not a.log:
        raise SystemExit("can2lcm: --capture needs --log FILE")
    if a.capture and (a.duration is not None or a.lcm_url):
        raise SystemExit("can2lcm: --duration and --lcm-url are for a live --bus")
    if a.log and a.lcm_url:
        raise SystemExit("can2lcm: --lcm-url publishes live instead of --log; give one of them")
    if a.duration is not None and not a.duration > 0:
        raise SystemExit("can2lcm: --duration takes a positive number of seconds")
    conv = Converter(m_per_count(a.params))
    if a.capture:
        frames, problems = canlog.frames_of(a.capture, "can2lcm")
        if not frames:
            raise SystemExit(f"can2lcm: no frame could be read from '{a.capture}'" +
                             (f" ({problems[0]})" if problems else ""))
    sink = Sink(a.log, a.lcm_url)
    try:
        if a.capture:
            for msg in frames:
                sink.put(conv.feed(msg))
            sink.put(conv.flush())
            rc = 0
        else:
            rc = live(a, conv, sink)
            problems = []
    except WriteFailed as e:
        raise SystemExit(f"{e} after {conv.frames} frames")
    finally:
        sink.close()
    print(f"can2lcm: {conv.frames} frames, {conv.cycles} cycles" + (f" to {a.log}" if a.log else " published"),
          file=sys.stderr)
    if problems:
        print(f"can2lcm: '{a.capture}' is damaged {problems[0]}: the frames that could be read were converted",
              file=sys.stderr)
        return exits.BAD_INPUT
    return rc



def add_parser(sub):
    p = cli.add_parser(sub, "can2lcm", __doc__)
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--bus", metavar="URL", help=f"a live bus: {canbus.URLS}")
    src.add_argument("--capture", metavar="FILE", help="a capture file instead of a bus")
    p.add_argument("--log", metavar="FILE", help="write an LCM log (else publish live on LCM)")
    p.add_argument("--lcm-url", metavar="URL", help="publish here (without --log; default: LCM's own)")
    p.add_argument("--duration", type=float, metavar="S", help="live: stop after this many seconds")
    p.add_argument("--params", metavar="FILE", help="a parameter file for model.enc_m_per_count "
                   "(default: params.csv's)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=run)
