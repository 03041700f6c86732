"""Where Tandem's files are: the checkout, the build, the venv, the contracts
(one definition; every tool takes them from here)."""
import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BUILD = Path(os.environ.get("TANDEM_BUILD", ROOT / "build"))
VENV = Path(os.environ.get("TANDEM_VENV", ROOT / ".venv"))

DBC = ROOT / "firmware" / "proto" / "tandem.dbc"
PARAMS_CSV = ROOT / "firmware" / "params" / "params.csv"
FIGURES_CSV = ROOT / "firmware" / "params" / "figures.csv"
SCENARIOS = ROOT / "hil" / "scenarios"
LCMTYPES = ROOT / "lcmtypes"

HIL = BUILD / "hil" / "tandem_hil"
HUB = BUILD / "host" / "tandem_hub"
CALIBRATE = BUILD / "calibration" / "tandem_calibrate"
PLANAR = BUILD / "theory" / "tandem_planar"
KIN = BUILD / "theory" / "tandem_kin"
TANDEM = ROOT / "tandem"


def target_build(board, numeric):
    """the folder of a cross build (./tandem build --target BOARD --numeric NUMERIC)"""
    return ROOT / f"build-{board}-{numeric}"


def scenario(name):
    """a scenario file: a path as given, or hil/scenarios/NAME.scn; None where neither exists"""
    p = Path(name)
    if p.is_file():
        return p
    q = SCENARIOS / f"{name}.scn"
    return q if q.is_file() else None


def scenario_names():
    return sorted(p.stem for p in SCENARIOS.glob("*.scn"))


def scenario_args(verb, rest):
    """the scenario a verb's arguments name first (its file) and the options after it; SystemExit saying
    which scenarios there are where none is named or the name is none of them"""
    if not rest or rest[0].startswith("-"):
        raise SystemExit(f"{verb}: name a scenario first (one of: {', '.join(scenario_names())}, or a .scn file)")
    sc = scenario(rest[0])
    if sc is None:
        raise SystemExit(f"{verb}: no scenario '{rest[0]}'; there are: {' '.join(scenario_names())}")
    return sc, rest[1:]
