"""An LCM log file read without trusting it: every event's header checked
(the sync word, the lengths against what is left of the file), damage
reported with its offset instead of a crash, reading resumed at the next
sync word. The format (LCM's event log): per event, big-endian, the sync
word 0xEDA1DA01, the event number (int64), the timestamp (int64, us), the
channel's length (int32), the data's length (int32), the channel, the data.
Types are told by the 8-byte fingerprint that opens each message."""
import re
import struct
from dataclasses import dataclass, field
from pathlib import Path

from tandem_tools import paths

SYNC = 0xEDA1DA01
HEADER = struct.Struct(">IqqII")
MAX_CHANNEL = 256  # LCM's own limit on a channel name


@dataclass
class Event:
    number: int
    timestamp: int
    channel: str
    data: bytes
    offset: int


@dataclass
class Damage:
    offset: int
    what: str


@dataclass
class LogFile:
    path: str
    size: int
    events: list = field(default_factory=list)
    damage: list = field(default_factory=list)


def read(path):
    """every readable event of the file, and where it is damaged"""
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"'{path}' is a folder, not an LCM log")
    if p.exists() and not p.is_file():
        raise ValueError(f"'{path}' is not a regular file (a FIFO, a device): an LCM log is read from a file")
    blob = p.read_bytes()
    log = LogFile(str(path), len(blob))
    at = 0
    while at < len(blob):
        if len(blob) - at < HEADER.size:
            log.damage.append(Damage(at, f"the file ends inside an event header ({len(blob) - at} bytes left)"))
            break
        sync, number, stamp, clen, dlen = HEADER.unpack_from(blob, at)
        problem = None
        if sync != SYNC:
            problem = "no sync word where an event should start"
        elif not 0 < clen <= MAX_CHANNEL:
            problem = f"a channel name of {clen} bytes"
        elif len(blob) - at < HEADER.size + clen:
            problem = "the file ends inside an event's channel name"
        elif dlen > len(blob) - at - HEADER.size - clen:
            problem = (f"an event of {dlen} data bytes where {max(0, len(blob) - at - HEADER.size - clen)} are left"
                       " (cut short, or its length is damaged)")
        if problem is None:
            start = at + HEADER.size
            try:
                channel = blob[start:start + clen].decode("ascii")
            except UnicodeDecodeError:
                channel, problem = None, "a channel name that is not text"
        if problem is not None:
            nxt = blob.find(struct.pack(">I", SYNC), at + 1)
            log.damage.append(Damage(at, problem + (f"; {nxt - at} bytes skipped to the next event" if nxt > 0
                                                    else "; nothing readable after it")))
            if nxt < 0:
                break
            at = nxt
            continue
        data = blob[start + clen:start + clen + dlen]
        log.events.append(Event(number, stamp, channel, data, at))
        at = start + clen + dlen
    if not log.events and log.size and log.damage and log.damage[0].offset == 0:
        raise ValueError(f"'{path}' " + what_starts(path))
    return log


def what_starts(path):
    """what a file with no readable event at its start is: a log cut short in its first event, or none"""
    with open(path, "rb") as f:
        head = f.read(4)
    return ("is an LCM log cut short inside its first event" if head == struct.pack(">I", SYNC)
            else "is not an LCM log (no event at its start)")


def types():
    """{fingerprint: the project's generated Python type} (build/gen/python)"""
    from tandem_tools import lcmlog
    return {t._get_packed_fingerprint(): t for t in lcmlog.decoders().values()}


def units():
    """{(type name, field): unit} from the lcmtypes/*.lcm comments: a line's
    bracketed units, in order, belong to the fields declared on it (one unit
    for all of them when there is one)"""
    out = {}
    for f in sorted(paths.LCMTYPES.glob("*.lcm")):
        text = f.read_text()
        name = re.search(r"struct\s+(\w+)", text).group(1)
        for line in text.splitlines():
            code, _, comment = line.partition("//")
            fields = re.findall(r"\b(?:int8_t|int16_t|int32_t|int64_t|float|double|boolean|byte|string)\s+(\w+)", code)
            marks = re.findall(r"\[([^\]]*)\]", comment)
            if not fields or not marks:
                continue
            for k, fld in enumerate(fields):
                out[(name, fld)] = marks[k] if len(marks) == len(fields) else marks[0]
    return out
