"""The DBC is the one definition of the bus: the generated C and cantools agree
byte for byte, and the cyclic traffic fits the bus budget (docs/protocol.md)."""
import random
import subprocess

import cantools
import pytest

from conftest import BUILD, ROOT

DBC = ROOT / "firmware" / "proto" / "tandem.dbc"
PACK = BUILD / "tests" / "proto_pack"
db = cantools.database.load_file(str(DBC))


def c_pack(name, raw):
    out = subprocess.run([str(PACK), name, *map(str, raw)], capture_output=True, text=True, check=True)
    return bytes.fromhex(out.stdout.strip())


def raw_range(sig):
    lo = -(1 << (sig.length - 1)) if sig.is_signed else 0
    hi = (1 << (sig.length - 1)) - 1 if sig.is_signed else (1 << sig.length) - 1
    return lo, hi


@pytest.mark.parametrize("name", ["DRIVE1_FB", "SENSORS", "DRIVE_CMD", "HOST_CMD", "TELEMETRY"])
def test_c_and_cantools_pack_the_same_bytes(name):
    msg = db.get_message_by_name(name)
    rng = random.Random(1234)
    for trial in range(200):
        raw = {}
        for s in msg.signals:
            lo, hi = raw_range(s)
            raw[s.name] = lo if trial == 0 else hi if trial == 1 else rng.randint(lo, hi)
        py = msg.encode(raw, scaling=False)
        c = c_pack(name, [raw[s.name] for s in msg.signals])
        assert c == py, (name, raw)
        # and the physical values cantools reads back are raw * scale + offset
        phys = msg.decode(c, decode_choices=False)
        for s in msg.signals:
            assert phys[s.name] == pytest.approx(raw[s.name] * s.scale + s.offset, abs=1e-12)


def frame_bits_worst_case(dlc):
    """Classic CAN, 11-bit id: 34 + 8n bits are stuffable (SOF..CRC), at worst one
    stuff bit per 4 after the first; 13 more for CRC delimiter, ACK, EOF, IFS."""
    stuffable = 34 + 8 * dlc
    return stuffable + (stuffable - 1) // 4 + 13


def test_cyclic_bus_load_at_1_khz_is_at_most_60_percent():
    bitrate = 1_000_000
    cyclic = [m for m in db.messages if m.cycle_time == 1]
    assert {m.name for m in cyclic} == {"SYNC", "DRIVE1_FB", "DRIVE2_FB", "SENSORS", "DRIVE_CMD"}
    load = sum(frame_bits_worst_case(m.length) * 1000 for m in cyclic) / bitrate
    assert frame_bits_worst_case(8) == 135 and frame_bits_worst_case(0) == 55  # textbook values
    assert load <= 0.60, load
    # the slower cyclic frames (telemetry, heartbeats) fit in what is left
    everything = sum(frame_bits_worst_case(m.length) * 1000 / m.cycle_time for m in db.messages if m.cycle_time)
    assert everything / bitrate < 0.65
    print(f"cyclic 1 kHz load {100 * load:.1f} %, all periodic traffic {100 * everything / bitrate:.1f} %")


def test_both_drives_report_in_one_layout_the_controller_decodes_with_one_unpack():
    # fw_app.c decodes DRIVE2_FB with DRIVE1_FB's unpack: every signal in the same place with the same scaling
    d1, d2 = db.get_message_by_name("DRIVE1_FB"), db.get_message_by_name("DRIVE2_FB")

    def layout(m):
        return [(s.name, s.start, s.length, s.byte_order, s.is_signed, s.scale, s.offset, s.minimum, s.maximum,
                 s.unit) for s in sorted(m.signals, key=lambda s: s.start)]
    assert d1.length == d2.length and len(d1.signals) >= 4
    assert layout(d1) == layout(d2)
