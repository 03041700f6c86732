#!/usr/bin/env python3
"""Generate the C++ names of the HIL's figures from the one figures schema
(figures.csv: name, unit, kinds, meaning).

  tandem_figures_gen.h - tandem::fig::NAME, one constant per figure (a judge
                         writes a figure by its constant: a misspelt name does
                         not compile), and fig::kAll, the whole table.
"""
import csv
import re
import sys
from pathlib import Path


def load(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(l for l in f if l.strip() and not l.lstrip().startswith("#")))
    names = [r["name"] for r in rows]
    if len(set(names)) != len(names):
        raise SystemExit(f"{path}: a figure named twice")
    for r in rows:
        if not re.fullmatch(r"[a-z][a-z0-9_]*", r["name"]) or not r["kinds"].split() or not r["meaning"]:
            raise SystemExit(f"{path}: '{r['name']}' needs a C name, its kinds and its meaning")
    return rows


def main(src, out_dir):
    rows = load(src)
    c = lambda s: s.replace("\\", "\\\\").replace('"', '\\"')  # noqa: E731
    lines = ["/* Generated from firmware/params/figures.csv by gen_figures.py. Do not edit. */",
             "#pragma once", "", "namespace tandem {", "namespace fig {", "",
             "struct Figure {", "    const char *name, *unit, *kinds, *meaning;", "};", ""]
    for r in rows:
        lines.append(f'inline constexpr char {r["name"]}[] = "{r["name"]}";  // [{c(r["unit"])}] {c(r["meaning"])}')
    lines += ["", "inline constexpr Figure kAll[] = {"]
    for r in rows:
        lines.append(f'    {{{r["name"]}, "{c(r["unit"])}", "{c(r["kinds"])}", "{c(r["meaning"])}"}},')
    lines += ["};", "", "}  // namespace fig", "}  // namespace tandem", ""]
    out = Path(out_dir) / "tandem_figures_gen.h"
    text = "\n".join(lines)
    if not out.exists() or out.read_text() != text:
        out.write_text(text)


if __name__ == "__main__":
    main(*sys.argv[1:3])
