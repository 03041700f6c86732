"""Read a Tandem LCM log into numpy arrays, one table per channel."""
import importlib.util
import sys
import threading

import numpy as np

from tandem_tools import paths

# the project's channels and the lcmtypes/ type each carries
CHANNELS = {"TANDEM_CTL": "ctl_state_t", "TANDEM_TRUTH": "truth_t", "TANDEM_CAN": "can_frame_t",
            "TANDEM_EVENT": "event_t", "TANDEM_PARAMS": "params_t", "TANDEM_BUS": "bus_cycle_t"}


_TYPES = {}
_TYPES_LOCK = threading.Lock()  # (compare reads logs from several threads: the package is imported once, whole)


def types_package():
    """the Python package lcm-gen made of lcmtypes/ (build/gen/python/tandem), imported by its path"""
    with _TYPES_LOCK:
        if "pkg" not in _TYPES:
            pkg = paths.BUILD / "gen" / "python" / "tandem"
            if not (pkg / "__init__.py").is_file():
                raise SystemExit(f"the LCM types are not built ({pkg}; ./tandem build makes them)")
            spec = importlib.util.spec_from_file_location("tandem", pkg / "__init__.py",
                                                          submodule_search_locations=[str(pkg)])
            mod = importlib.util.module_from_spec(spec)
            sys.modules["tandem"] = mod  # (its modules import each other by the package's name)
            spec.loader.exec_module(mod)
            _TYPES["pkg"] = mod
        return _TYPES["pkg"]


def decoders():
    """{channel: its generated type}"""
    pkg = types_package()
    return {ch: getattr(pkg, t) for ch, t in CHANNELS.items()}


def read(path, damage=None):
    """{channel: list of decoded messages} and {channel: [timestamps]}, from the log read without trusting
    it (lcmfile.read: damaged events skipped, never a crash). Where damage is a list, what was skipped goes
    into it as "offset N: what" (an event whose data does not decode as its channel's type too)"""
    import struct

    from tandem_tools import lcmfile
    dec = decoders()
    log = lcmfile.read(path)
    msgs, stamps = {}, {}
    if damage is not None:
        damage.extend(f"offset {d.offset}: {d.what}" for d in log.damage)
    for ev in log.events:
        t = dec.get(ev.channel)
        try:
            m = t.decode(ev.data) if t else ev.data
        except (ValueError, struct.error, IndexError, UnicodeDecodeError, OverflowError, MemoryError) as e:
            if damage is not None:
                damage.append(f"offset {ev.offset}: a {ev.channel} event that does not decode ({e})")
            continue
        msgs.setdefault(ev.channel, []).append(m)
        stamps.setdefault(ev.channel, []).append(ev.timestamp)
    return msgs, stamps


def table(msgs):
    """Numeric fields of a list of LCM messages as {field: np.array}."""
    if not msgs:
        return {}
    out = {}
    for f in msgs[0].__slots__:
        v = getattr(msgs[0], f)
        if isinstance(v, (int, float, bool)):
            out[f] = np.array([getattr(m, f) for m in msgs])
    return out
