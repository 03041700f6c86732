"""Read a Tandem LCM log into numpy arrays, one table per channel."""
import os
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]


def _types_path():
    build = Path(os.environ.get("TANDEM_BUILD", ROOT / "build"))
    p = build / "gen" / "python"
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))


def decoders():
    _types_path()
    from tandem import ctl_state_t, truth_t, can_frame_t, event_t, params_t, bus_cycle_t  # noqa: E402
    return {
        "TANDEM_CTL": ctl_state_t,
        "TANDEM_TRUTH": truth_t,
        "TANDEM_CAN": can_frame_t,
        "TANDEM_EVENT": event_t,
        "TANDEM_PARAMS": params_t,
        "TANDEM_BUS": bus_cycle_t,
    }


def read(path):
    """{channel: list of decoded messages} and {channel: [timestamps]}."""
    import lcm
    dec = decoders()
    msgs, stamps = {}, {}
    for ev in lcm.EventLog(str(path), "r"):
        t = dec.get(ev.channel)
        m = t.decode(ev.data) if t else ev.data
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
