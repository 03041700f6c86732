"""A sweep's spec (TOML) read and checked whole before any run: its keys, the
scenarios and builds, seeds and draws, each parameter's number, range or values
against params.csv's ranges, the poles and the squeeze (tandem_tools/sweep.py
runs what it allows)."""
import csv
import math
import tomllib
from pathlib import Path

from tandem_tools import paths

SCENARIOS = paths.SCENARIOS


class SpecError(Exception):
    pass


MAX_RUNS = 100_000  # runs in one sweep (scenarios x builds x seeds x draws): a day of runs on a workstation


def whole(x):
    return isinstance(x, int) and not isinstance(x, bool)


def number(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def pair(x):
    return isinstance(x, list) and len(x) == 2 and all(number(v) for v in x)


def schema():
    """{name: (unit, default, min, max)} from params.csv."""
    rows = {}
    with open(paths.PARAMS_CSV, newline="") as f:
        lines = [l for l in f if l.strip() and not l.lstrip().startswith("#")]
    for r in csv.DictReader(lines):
        rows[r["name"]] = (r["unit"], float(r["default"]), float(r["min"]), float(r["max"]))
    return rows


def load_spec(path):
    if Path(path).is_dir():
        raise SpecError(f"'{path}' is a folder, not a spec file")
    try:
        spec = tomllib.loads(Path(path).read_text())
    except FileNotFoundError:
        raise SpecError(f"no spec file '{path}'")
    except OSError as e:
        raise SpecError(f"cannot read the spec '{path}': {e.strerror}")
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise SpecError(f"{path}: not a TOML file: {e}")
    return check_spec(spec, str(path))


def check_spec(spec, where="spec"):
    known = {"scenarios", "numeric", "seeds", "draws", "draw_seed", "params", "poles", "squeeze", "gains"}
    for k in spec:
        if k not in known:
            raise SpecError(f"{where}: unknown key '{k}' (known: {', '.join(sorted(known))})")
    all_scn = sorted(p.stem for p in SCENARIOS.glob("*.scn"))
    scn = spec.get("scenarios", "all")
    scn = all_scn if scn == "all" else scn
    if not isinstance(scn, list) or not scn:
        raise SpecError(f"{where}: scenarios must be 'all' or a list of {', '.join(all_scn)}")
    for x in scn:
        if x not in all_scn:
            raise SpecError(f"{where}: scenarios: '{x}' is none of {', '.join(all_scn)}")
    num = spec.get("numeric", ["float"])
    if num != "alternate" and (not isinstance(num, list) or not num):
        raise SpecError(f"{where}: numeric must be a list of float/fixed or 'alternate'")
    for x in [] if num == "alternate" else num:
        if x not in ("float", "fixed"):
            raise SpecError(f"{where}: numeric: '{x}' is not a build (float, fixed)")
    seeds = spec.get("seeds", [1])
    if whole(seeds):
        if not 1 <= seeds <= MAX_RUNS:
            raise SpecError(f"{where}: seeds = {seeds}: a count from 1 to {MAX_RUNS}")
        seeds = list(range(1, seeds + 1))
    if not isinstance(seeds, list) or not seeds or len(seeds) > MAX_RUNS or any(not whole(x) or x < 0 for x in seeds):
        raise SpecError(f"{where}: seeds must be a count or a list of whole numbers >= 0 (at most {MAX_RUNS})")
    draws = spec.get("draws", 0)
    if not whole(draws) or not 0 <= draws <= MAX_RUNS:
        raise SpecError(f"{where}: draws must be a whole number from 0 to {MAX_RUNS}")
    draw_seed = spec.get("draw_seed", 1)
    if not whole(draw_seed) or draw_seed < 0:
        raise SpecError(f"{where}: draw_seed must be a whole number >= 0, not {draw_seed!r}")
    sch = schema()
    params = spec.get("params", {})
    if not isinstance(params, dict):
        raise SpecError(f"{where}: [params] is a table of parameter names")
    for name, v in params.items():
        if name not in sch:
            raise SpecError(f"{where}: [params] '{name}' is not a parameter of params.csv")
        _, _, lo_ok, hi_ok = sch[name]

        def in_range(x, what):
            if not number(x) or not lo_ok <= x <= hi_ok:
                raise SpecError(f"{where}: [params] '{name}': {what} {x!r} is not a number in params.csv's range "
                                f"[{lo_ok:g}, {hi_ok:g}]")
        if isinstance(v, dict):
            extra = set(v) - {"range", "log", "values"}
            if extra or ("range" in v) == ("values" in v):
                raise SpecError(f"{where}: [params] '{name}' wants range = [lo, hi] (and log = true|false) or "
                                f"values = [...], one of them" + (f"; not {', '.join(sorted(extra))}" if extra else ""))
            if "range" in v:
                if not pair(v["range"]):
                    raise SpecError(f"{where}: [params] '{name}': range wants two numbers [lo, hi], not {v['range']!r}")
                lo, hi = v["range"]
                in_range(lo, "range's low end")
                in_range(hi, "range's high end")
                if not lo <= hi:
                    raise SpecError(f"{where}: [params] '{name}': range [{lo}, {hi}] is empty")
                if not isinstance(v.get("log", False), bool):
                    raise SpecError(f"{where}: [params] '{name}': log is true or false")
                if v.get("log") and lo <= 0:
                    raise SpecError(f"{where}: [params] '{name}': a log range needs lo > 0")
            else:
                if not isinstance(v["values"], list) or not v["values"]:
                    raise SpecError(f"{where}: [params] '{name}': values wants a list of numbers")
                for x in v["values"]:
                    in_range(x, "the value")
        elif v != "schema":
            in_range(v, "the value")
    poles = spec.get("poles", {})
    if not isinstance(poles, dict):
        raise SpecError(f"{where}: [poles] takes payload and arms, each {{ omega = [lo, hi], zeta = [lo, hi] }}")
    for k, v in poles.items():
        if k not in ("payload", "arms") or not isinstance(v, dict) or set(v) != {"omega", "zeta"}:
            raise SpecError(f"{where}: [poles] takes payload and arms, each {{ omega = [lo, hi], zeta = [lo, hi] }}")
        for what, top in (("omega", 1e4), ("zeta", 10.0)):
            r = v[what]
            if not pair(r) or not 0 < r[0] <= r[1] <= top:
                raise SpecError(f"{where}: [poles] {k}: {what} wants [lo, hi] with 0 < lo <= hi <= {top:g}, not {r!r}")
    gains = spec.get("gains", "drawn")
    if gains not in ("drawn", "designed"):
        raise SpecError(f"{where}: gains is 'drawn' (the [poles], else params.csv's) or 'designed' (./tandem "
                        f"design on each drawn testbed), not {gains!r}")
    if gains == "designed" and poles:
        raise SpecError(f"{where}: gains = 'designed' places the poles itself: no [poles] with it")
    if draws == 0 and any(isinstance(v, dict) and "range" in v or v == "schema" for v in params.values()):
        raise SpecError(f"{where}: ranges are drawn: set draws > 0")
    squeeze = spec.get("squeeze")
    if squeeze is not None and (not pair(squeeze) or not 0 <= squeeze[0] <= squeeze[1]):
        raise SpecError(f"{where}: squeeze wants [lo, hi] with 0 <= lo <= hi (0: what friction needs, 1: what the "
                        "springs allow)")
    n_runs = len(scn) * len(num) * len(seeds) * max(1, draws)
    if n_runs > MAX_RUNS:
        raise SpecError(f"{where}: {n_runs} runs ({len(scn)} scenarios x {len(num)} builds x {len(seeds)} seeds x "
                        f"{max(1, draws)} draws); a sweep takes at most {MAX_RUNS}")
    return dict(scenarios=scn, numeric=num, seeds=seeds, draws=draws, draw_seed=draw_seed,
                params=params, poles=poles, squeeze=squeeze, gains=gains)
