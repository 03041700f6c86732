"""CAN frames from files and their meaning by the DBC: a Tandem LCM log's
TANDEM_CAN channel or any capture python-can reads, decoded with the value
tables."""
from pathlib import Path

from tandem_tools import paths

LCM_MAGIC = bytes.fromhex("EDA1DA01")


def dbc():
    import cantools
    return cantools.database.load_file(str(paths.DBC))


def decoded(db, msg):
    try:
        m = db.get_message_by_frame_id(msg.arbitration_id)
    except KeyError:
        return None, None
    try:
        return m.name, m.decode(msg.data, decode_choices=False)
    except Exception:  # wrong length etc.: shown raw
        return m.name, None


def labelled(db, msg):
    """(message name, [(signal, number, value name or "", unit)]) with the DBC's value tables, or (name, None)"""
    name, sig = decoded(db, msg)
    if not sig:
        return name, None
    m = db.get_message_by_frame_id(msg.arbitration_id)
    out = []
    for k, v in sig.items():
        s = m.get_signal_by_name(k)
        label = str(s.choices[v]) if s.choices and v in s.choices else ""
        out.append((k, v, label, s.unit or ""))
    return name, out


def lcm_frames(path):
    """a Tandem LCM log's TANDEM_CAN channel as python-can messages, and the log's damage"""
    import can
    from tandem_tools import lcmfile, lcmlog
    log = lcmfile.read(path)
    frame_t = lcmlog.decoders()["TANDEM_CAN"]
    out = []
    for ev in log.events:
        if ev.channel == "TANDEM_CAN" and ev.data[:8] == frame_t._get_packed_fingerprint():
            f = frame_t.decode(ev.data)
            if 0 <= f.dlc <= 8:
                out.append(can.Message(timestamp=f.utime * 1e-6, arbitration_id=f.id, data=bytes(f.data[:f.dlc]),
                                       is_extended_id=False))
    return out, [f"at byte {d.offset}: {d.what}" for d in log.damage]


def frames_of(path, who="can decode"):
    """(messages, problems): a Tandem LCM log, or any capture python-can reads; what could be read, and where it
    stopped being readable. Bad input is a SystemExit naming `who`."""
    import can
    p = Path(path)
    if p.is_dir():
        raise SystemExit(f"{who}: '{path}' is a folder, not a capture")
    if not p.exists():
        raise SystemExit(f"{who}: no file '{path}'")
    if p.stat().st_size == 0:
        raise SystemExit(f"{who}: '{path}' is empty")
    with open(p, "rb") as f:
        head = f.read(4)
    if head == LCM_MAGIC:
        try:
            return lcm_frames(p)
        except ValueError as e:
            raise SystemExit(f"{who}: {e}")
    try:
        reader = can.LogReader(str(p))
    except ValueError as e:  # an extension python-can has no reader for
        raise SystemExit(f"{who}: {e} (a Tandem LCM log, or a capture: .log (candump -l), .asc, .blf, .csv)")
    except Exception as e:  # a reader that fails on the file's first bytes (an empty .blf, ...)
        raise SystemExit(f"{who}: '{path}' cannot be read as its extension says: {type(e).__name__}: {e}")
    out, problems = [], []
    try:
        for msg in reader:
            out.append(msg)
    except Exception as e:  # a line cut by Ctrl-C, bytes that are not text, a damaged binary capture
        problems.append(f"after frame {len(out)}: {type(e).__name__}: {e}")
    return out, problems
