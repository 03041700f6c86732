#!/usr/bin/env python3
"""Generate tandem_proto_meta.h from the DBC: what cantools' C generator leaves
out and the firmware, the HIL and the host tools would otherwise retype.

  - each signal's scaling: TANDEM_PROTO_<MSG>_<SIG>_SCALE and _OFFSET (double
    literals, for host code), _RAW_MIN and _RAW_MAX (the raw integer range its
    bits hold), and _EXP10 where the scale is an exact power of
    ten with no offset (integer, for the fixed-point firmware: value =
    raw * 10^EXP10);
  - each value table (VAL_) as a name lookup,
    tandem_proto_<msg>_<sig>_name(value) -> "NAME" or NULL (static inline, so a
    translation unit that does not call it pays nothing).

The choice constants themselves (TANDEM_PROTO_<MSG>_<SIG>_<NAME>_CHOICE) and
cycle times come from cantools' own header.
"""
import decimal
import sys
from pathlib import Path

import cantools


def cid(name):
    return name.upper()


def exp10_of(scale):
    """k when scale == 10**k exactly (as the DBC writes it), else None."""
    d = decimal.Decimal(repr(scale)).normalize()
    sign, digits, exp = d.as_tuple()
    if sign or digits != (1,):
        return None
    return exp


def main(dbc_path, out_dir):
    db = cantools.database.load_file(dbc_path)
    lines = [
        "/* Generated from firmware/proto/tandem.dbc by gen_proto_meta.py. Do not edit. */",
        "#ifndef TANDEM_PROTO_META_H",
        "#define TANDEM_PROTO_META_H",
        "",
        "#include <stddef.h>",
        "",
    ]
    for m in db.messages:
        lines.append(f"/* {m.name} (0x{m.frame_id:03X}) */")
        for s in m.signals:
            base = f"TANDEM_PROTO_{cid(m.name)}_{cid(s.name)}"
            lines.append(f"#define {base}_SCALE ({float(s.scale)!r})")
            lines.append(f"#define {base}_OFFSET ({float(s.offset)!r})")
            lo = -(1 << (s.length - 1)) if s.is_signed else 0
            hi = (1 << (s.length - 1)) - 1 if s.is_signed else (1 << s.length) - 1
            lines.append(f"#define {base}_RAW_MIN ({lo}L)")
            lines.append(f"#define {base}_RAW_MAX ({hi}L)")
            e = exp10_of(s.scale)
            if e is not None and s.offset == 0:
                lines.append(f"#define {base}_EXP10 ({e})")
        for s in m.signals:
            if not s.choices:
                continue
            fn = f"tandem_proto_{m.name.lower()}_{s.name.lower()}_name"
            lines.append(f"/* {m.name}.{s.name} value -> its DBC name, NULL for a value without one */")
            lines.append(f"static inline const char *{fn}(long value)")
            lines.append("{")
            lines.append("    switch (value) {")
            for v, name in sorted(s.choices.items()):
                lines.append(f"    case {int(v)}: return \"{name}\";")
            lines.append("    default: return NULL;")
            lines.append("    }")
            lines.append("}")
        lines.append("")
    lines += ["#endif", ""]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "tandem_proto_meta.h").write_text("\n".join(lines))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
