"""The figures a HIL run reports (the report's "figures"), from the one schema
firmware/params/figures.csv: name, unit, the kinds that report each, what it
is. The judges write them by these names (tandem_figures_gen.h); compare,
sweep and the tests take names and units from here."""
import csv
from functools import lru_cache

from tandem_tools import paths


@lru_cache(maxsize=None)
def schema():
    """{name: {"unit": ..., "kinds": [...], "meaning": ...}} in the file's order"""
    with open(paths.FIGURES_CSV, newline="") as f:
        rows = csv.DictReader(line for line in f if line.strip() and not line.lstrip().startswith("#"))
        return {r["name"]: {"unit": r["unit"], "kinds": r["kinds"].split(), "meaning": r["meaning"]} for r in rows}


def name(n):
    """a figure's name, checked against the schema (a KeyError names a figure no judge reports)"""
    if n not in schema():
        raise KeyError(f"no figure '{n}' in {paths.FIGURES_CSV.name}")
    return n


def unit(n):
    return schema()[name(n)]["unit"]


def of_kind(kind):
    """the figures a kind reports, in the schema's order"""
    return [n for n, f in schema().items() if kind in f["kinds"]]
