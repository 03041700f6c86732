#!/usr/bin/env python3
"""Generate C headers from the one parameter schema (params.csv).

  ctl_params_gen.h   - the firmware's table (ctl.* and model.*): names, units and
                       decimal (mantissa, exponent) default/min/max, so the core
                       converts them with integer arithmetic in either numeric build.
  tandem_params_all.h - every parameter (plant, ctl, model, scenario) as doubles,
                       for the host side (HIL, tools' C helpers).
"""
import csv
import decimal
import sys
from pathlib import Path


def load(path):
    rows = []
    with open(path, newline="") as f:
        lines = [l for l in f if l.strip() and not l.lstrip().startswith("#")]
    for r in csv.DictReader(lines):
        for k in ("default", "min", "max"):
            decimal.Decimal(r[k])  # validates
        rows.append(r)
    names = [r["name"] for r in rows]
    if len(set(names)) != len(names):
        raise SystemExit("params.csv: duplicate names")
    return rows


def to_decimal(text):
    """'2.44140625e-6' -> (244140625, -14): exact, mantissa fits int32."""
    d = decimal.Decimal(text).normalize()
    sign, digits, exp = d.as_tuple()
    m = int("".join(map(str, digits))) if digits else 0
    if sign:
        m = -m
    if abs(m) > 2**31 - 1:
        raise SystemExit(f"params.csv: {text} has too many digits for an int32 mantissa")
    return m, exp


def schema_hash(rows):
    """The firmware table's identity: FNV-1a (32 bits) over each ctl.*/model.* row's index order, name,
    unit and exact range ("name,unit,min_m,min_e,max_m,max_e\\n"). A board and a host that agree on it
    agree on what every PARAM_WRITE index means and takes; defaults and descriptions are left out (a run
    writes every value). The HIL reads it from the board over UDS (22 F1A1) before it writes any value."""
    h = 0x811C9DC5
    for r in rows:
        if r["name"].split(".")[0] not in ("ctl", "model"):
            continue
        lo, hi = to_decimal(r["min"]), to_decimal(r["max"])
        for b in f"{r['name']},{r['unit']},{lo[0]},{lo[1]},{hi[0]},{hi[1]}\n".encode():
            h = ((h ^ b) * 0x01000193) & 0xFFFFFFFF
    return h


def cid(name):
    return name.replace(".", "_").upper()


def main(csv_path, out_dir):
    rows = load(csv_path)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fw = [r for r in rows if r["name"].split(".")[0] in ("ctl", "model")]
    if len(fw) > 255:
        raise SystemExit("params.csv: the firmware table holds at most 255 entries")
    lines = [
        "/* Generated from firmware/params/params.csv by gen_params.py. Do not edit. */",
        "#ifndef CTL_PARAMS_GEN_H",
        "#define CTL_PARAMS_GEN_H",
        "",
        "typedef enum {",
    ]
    for i, r in enumerate(fw):
        lines.append(f"    P_{cid(r['name'])} = {i},")
    lines += [f"    CTL_PARAM_COUNT = {len(fw)}", "} ctl_param_id_t;", "",
              "/* X(id, name, unit, def_m, def_e, min_m, min_e, max_m, max_e) */",
              "#define CTL_PARAM_TABLE(X) \\"]
    for r in fw:
        d, lo, hi = (to_decimal(r[k]) for k in ("default", "min", "max"))
        lines.append(
            f"    X(P_{cid(r['name'])}, \"{r['name']}\", \"{r['unit']}\", "
            f"{d[0]}, {d[1]}, {lo[0]}, {lo[1]}, {hi[0]}, {hi[1]}) \\")
    lines += ["", "/* the table's identity (gen_params.py schema_hash): UDS 22 F1A1 */",
              f"#define CTL_PARAM_SCHEMA_HASH 0x{schema_hash(rows):08X}u", "", "#endif", ""]
    (out / "ctl_params_gen.h").write_text("\n".join(lines))

    lines = [
        "/* Generated from firmware/params/params.csv by gen_params.py. Do not edit. */",
        "#ifndef TANDEM_PARAMS_ALL_H",
        "#define TANDEM_PARAMS_ALL_H",
        "",
        "typedef struct { const char *name, *unit; double def, min, max; const char *description; int fw_index; } tandem_param_info_t;",
        "",
        f"#define TANDEM_PARAM_COUNT {len(rows)}",
        f"#define TANDEM_PARAM_SCHEMA_HASH 0x{schema_hash(rows):08X}u  /* the firmware table's (UDS 22 F1A1) */",
        "static const tandem_param_info_t tandem_params_all[TANDEM_PARAM_COUNT] = {",
    ]
    fw_names = [r["name"] for r in fw]
    for r in rows:
        idx = fw_names.index(r["name"]) if r["name"] in fw_names else -1
        desc = r["description"].replace('"', "'")
        lines.append(
            f"    {{\"{r['name']}\", \"{r['unit']}\", {r['default']}, {r['min']}, {r['max']}, \"{desc}\", {idx}}},")
    lines += ["};", "", "#endif", ""]
    (out / "tandem_params_all.h").write_text("\n".join(lines))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
