"""Gains for a testbed's model by pole placement (eq. 3-41).

Gains for the cooperative law on a model (a calibrated parameter file, else
params.csv's defaults) by the thesis's pole placement: the designed error
system of eq. 3-40, each arm's and the payload's poles chosen, the gains of
eq. 3-41 following from the model (K_pm = M K_pmd, K_pi = W_i K_pid - k_i).
Without --poles each arm is made as fast as the controller's pre-flight
rules allow it with a margin (the sampling period, its spring's damping, the
arm observers' period limit) and at least five times as stiff as its spring
(where both margins do not fit but the rules do, the middle of what they
allow), and the payload's poles 2.5 times slower than the slower arm's (the
law's premise: arms faster than the payload), or slower where a
payload error of 20 times the position sensor's noise would take more than
half of a spring's deflection or of an arm's current headroom; critically
damped. With --poles the given ones are checked against the same rules, and refused
with the rule named. The controller's pre-flight stays the judge of every
command (currents, deflections, friction along each plan).

  design --params cal.csv --out gains.csv       then: ./tandem hil run transport --params gains.csv
  design --poles payload=40,1 arms=150,1 --out gains.csv
  design --poles arm1=200,1 arm2=60,1 --out gains.csv

The file written holds the model's rows it was given and the gains (ctl.kpmd,
ctl.kvmd, ctl.kp1d, ctl.kv1d, ctl.kp2d, ctl.kv2d), in params.csv's columns:
`./tandem hil run ... --params FILE` and `./tandem params write FILE` take it.
Exit: 0 written, 1 the poles asked for (or any the rules allow) do not fit
(the rule named, nothing written), 2 bad input.
"""
import math
import sys

from tandem_tools import cli, exits, paramcsv

PERIOD = 1e-3  # s: the control period (1 kHz, docs/control-law.md)
MARGIN = 0.8   # the share of each upper limit the automatic design uses
ARMS_OVER_PAYLOAD = 2.5  # the automatic payload poles: the arms' over this (the rule asks for 2)


def poles(w, z):
    """the magnitudes of a second-order system's poles, s^2 + 2 z w s + w^2: (slowest, fastest)"""
    if z >= 1:
        r = math.sqrt(z * z - 1)
        return w * (z - r), w * (z + r)
    return w, w


def limits(m, arms, payload):
    """the pre-flight's design rules (docs/control-law.md) for each arm's poles (a pair of (w, z)) and the
    payload's poles (w, z) on the model m: a list of (rule, what is wrong); empty where they fit"""
    out = []
    p_slow, p_fast = poles(*payload)
    a_fast = max(poles(*a)[1] for a in arms)
    spring_mode = math.sqrt((m["model.k1"] + m["model.k2"]) / m["model.M"])
    # the observers: as set, or (0) the controller's automatic poles (ctl_config.c)
    obs = m.get("ctl.obs_pole", 0) or max(4 * p_fast, 2 * spring_mode, 120)
    arm_obs = m.get("ctl.arm_obs_pole", 0) or max(3 * a_fast, 600)
    if obs < 1.5 * max(p_fast, spring_mode):
        out.append(("REFUSED_OBSERVER_TOO_SLOW", f"the payload observer at {obs:.4g} rad/s is under 1.5 times the "
                    f"payload's fastest pole ({p_fast:.4g}) and its spring mode ({spring_mode:.4g} rad/s)"))
    if arm_obs < 2 * a_fast:
        out.append(("REFUSED_OBSERVER_TOO_SLOW", f"the arm observers at {arm_obs:.4g} rad/s are under twice the "
                    f"arms' fastest pole ({a_fast:.4g} rad/s)"))
    for name, w in (("payload observer", obs), ("arm observers", arm_obs)):
        if w * PERIOD > 1:
            out.append(("REFUSED_TOO_FAST_FOR_PERIOD", f"the {name} at {w:.4g} rad/s times the period exceeds 1"))
    for i, arm in zip((1, 2), arms):
        a_slow, a_fast_i = poles(*arm)
        if a_fast_i * PERIOD > 0.25:
            out.append(("REFUSED_TOO_FAST_FOR_PERIOD", f"arm {i}'s fastest pole {a_fast_i:.4g} rad/s times the "
                        f"period is {a_fast_i * PERIOD:.3g} (at most 0.25)"))
        if not (a_slow >= 2 * p_slow and a_slow >= p_fast):
            out.append(("REFUSED_ARMS_NOT_FASTER", f"arm {i}'s slowest pole {a_slow:.4g} rad/s is not twice the "
                        f"payload's slowest ({p_slow:.4g}) and above its fastest ({p_fast:.4g})"))
        k, c, W = m[f"model.k{i}"], m[f"model.c{i}"], m[f"model.W{i}"]
        kpid = arm[0] ** 2
        if W * kpid < 5 * k:
            out.append(("REFUSED_SPRING_TOO_STIFF", f"arm {i}'s servo stiffness W{i} K_p{i}d = {W * kpid:.4g} N/m "
                        f"is under 5 k{i} = {5 * k:.4g} N/m"))
        if c / k * a_fast_i > 1.5:
            out.append(("REFUSED_SPRING_TOO_VISCOUS", f"spring {i}'s c{i}/k{i} = {c / k:.3g} s times arm {i}'s "
                        f"fastest pole {a_fast_i:.4g} rad/s is {c / k * a_fast_i:.3g} (at most 1.5)"))
    return out


def shares(m):
    """each arm's share of the feedback force (ctl_alloc_shares: -1 stiffness-proportional, -2 as ctl.alloc)"""
    a = m["ctl.alloc"] if m["ctl.alloc"] >= -0.5 else m["model.k1"] / (m["model.k1"] + m["model.k2"])
    fb = a if m["ctl.alloc_fb"] <= -1.5 else m["ctl.alloc_fb"]
    return abs(fb), abs(1 - fb)


def rooms(m):
    """what the pre-flight leaves each spring and each arm: the deflection (m) inside min(fault_defl,
    spring_travel) less the margin, and the carriage force (N) inside the current headroom"""
    return (min(m["ctl.fault_defl"], m["model.spring_travel"]) - m["ctl.defl_margin"],
            m["ctl.current_headroom"] * m["model.current_limit"] * m["model.force_per_amp"])


def headroom_payload_limit(m, w_arms):
    """the fastest payload pole (rad/s) at which a payload error of 20 times the position sensor's noise
    floor (the smallest the law is judged on) keeps each spring inside half its deflection headroom and each
    arm's current step (through K_pi) inside half its current headroom, with arm i at w_arms[i - 1]; and
    which"""
    e = 20 * max(m["plant.pos_noise"] * m["plant.noise"], m["plant.pos_res"])  # the sensors' datasheet figures
    defl_limit, force_room = rooms(m)
    f_in, M = m["ctl.f_in"], m["model.M"]
    best, why = math.inf, ""
    for i, sh, w_arm in zip((1, 2), shares(m), w_arms):
        if sh < 1e-9:
            continue
        k, W, fc = m[f"model.k{i}"], m[f"model.W{i}"], m[f"model.coulomb{i}"]
        kp = abs(W * w_arm ** 2 - k)
        for room, name in ((0.5 * (defl_limit * k - f_in) / (sh * M * e), f"spring {i}'s deflection headroom"),
                           (0.5 * (force_room - f_in - fc) * k / (kp * sh * M * e), f"arm {i}'s current headroom")):
            w = math.sqrt(room) if room > 0 else 0.0
            if w < best:
                best, why = w, name
    return best, why


def arm_pole(m, i):
    """arm i's critically damped pole: the fastest its rules allow (the period, the arm observers inside
    it, c_i / k_i times the pole at most 1.5) times MARGIN, and no slower than five times its spring's
    stiffness needs over MARGIN; where the two margins do not both fit but the rules do, the geometric
    middle of what they allow (the margin shared); (pole, None) or (None, the rule)"""
    k, c, W = m[f"model.k{i}"], m[f"model.c{i}"], m[f"model.W{i}"]
    top = min(0.25 / PERIOD, 1 / (3 * PERIOD))  # the arm observers at three times the arms' pole
    if c > 0:
        top = min(top, 1.5 * k / c)
    low = math.sqrt(5 * k / W)
    if MARGIN * top >= low / MARGIN:
        return MARGIN * top, None
    if top >= low:
        return math.sqrt(top * low), None
    return None, ("REFUSED_SPRING_TOO_STIFF", f"arm {i}'s servo must be at least {low:.4g} rad/s to be 5 times "
                  f"stiffer than spring {i}, but the period and the spring's damping allow {top:.4g} rad/s")


def squeeze_limits(m):
    """the physical limits the squeeze ctl.f_in alone breaks, before any gains: each spring's deflection
    f_in / k_i beyond its headroom, each arm's current for f_in and its friction beyond its headroom (the
    pre-flight's REFUSED_DEFLECTION1/2 and REFUSED_CURRENT1/2 at rest)"""
    out = []
    defl_limit, force_room = rooms(m)
    f_in = m["ctl.f_in"]
    for i in (1, 2):
        k, fc = m[f"model.k{i}"], m[f"model.coulomb{i}"]
        if f_in / k > defl_limit:
            out.append((f"REFUSED_DEFLECTION{i}", f"the squeeze {f_in:.4g} N deflects spring {i} by "
                        f"{1e3 * f_in / k:.4g} mm, beyond the {1e3 * defl_limit:.4g} mm its travel allows"))
        if f_in + fc > force_room:
            out.append((f"REFUSED_CURRENT{i}", f"the squeeze {f_in:.4g} N and arm {i}'s friction {fc:.4g} N "
                        f"need more than the {force_room:.4g} N its current headroom gives"))
    return out


def automatic(m):
    """each arm's critically damped poles (arm_pole), the payload's ARMS_OVER_PAYLOAD slower than the
    slower arm; or None and the rules that leave no room (the squeeze's physical limits first)"""
    physical = squeeze_limits(m)
    if physical:
        return None, physical
    found = [arm_pole(m, i) for i in (1, 2)]
    broken = [why for w, why in found if why]
    if broken:
        return None, broken
    w_arms = [w for w, _ in found]
    wp_room, why = headroom_payload_limit(m, w_arms)
    wp = min(min(w_arms) / ARMS_OVER_PAYLOAD, MARGIN * wp_room)
    if wp < 1:
        return None, [("HEADROOM", f"{why} leaves no room for a payload loop: a payload error of 20 times the "
                       "position sensor's noise would use it all")]
    arms, payload = tuple((w, 1.0) for w in w_arms), (wp, 1.0)
    return (arms, payload), limits(m, arms, payload)


def gains_of(design):
    """the gains (ctl.*) of each arm's and the payload's poles (((w, z), (w, z)), (w, z)): eq. 3-40's
    s^2 + 2 z w s + w^2"""
    arms, (wp, zp) = design
    g = {"ctl.kpmd": wp * wp, "ctl.kvmd": 2 * zp * wp}
    for i, (wa, za) in zip((1, 2), arms):
        g[f"ctl.kp{i}d"], g[f"ctl.kv{i}d"] = wa * wa, 2 * za * wa
    return g


def gains_for(m):
    """the automatic design's gains for the model m, and the rules it broke (no gains where any)"""
    d, broken = automatic(m)
    return (gains_of(d) if d and not broken else None), broken


def parse_poles(items):
    out = {}
    for it in items or []:
        try:
            name, val = it.split("=")
            w, z = (float(x) for x in val.split(","))
        except ValueError:
            raise SystemExit(f"design: --poles takes payload=OMEGA,ZETA and arms=OMEGA,ZETA (or arm1=, arm2=), "
                             f"not '{it}'")
        if name not in ("payload", "arms", "arm1", "arm2"):
            raise SystemExit(f"design: --poles names payload, arms, arm1 or arm2, not '{name}'")
        if not (w > 0 and z > 0):
            raise SystemExit(f"design: a pole's omega and zeta are positive, not '{it}'")
        out[name] = (w, z)
    return out


def run(a):
    schema = {r["name"]: r for r in paramcsv.rows()}
    m = paramcsv.defaults()
    given = []
    if a.params:
        try:
            rows = paramcsv.rows(a.params)
        except (OSError, UnicodeDecodeError) as e:
            raise SystemExit(f"design: cannot read '{a.params}': {e}")
        for r in rows:
            if not all(r.get(c) is not None for c in ("name", "unit", "default", "min", "max")):
                raise SystemExit(f"design: '{a.params}' is not a parameter file (name,unit,default,min,max,"
                                 "description columns)")
            if r.get("name") not in schema:
                raise SystemExit(f"design: '{a.params}': '{r.get('name')}' is not a parameter of params.csv")
            try:
                m[r["name"]] = float(r["default"])
            except (TypeError, ValueError):
                raise SystemExit(f"design: '{a.params}': {r['name']} has no number ('{r.get('default')}')")
            given.append(r)
    for it in a.set or []:
        if "=" not in it:
            raise SystemExit(f"design: --set takes NAME=VALUE, not '{it}'")
        name, _, val = it.partition("=")
        if name not in schema:
            raise SystemExit(f"design: --set: '{name}' is not a parameter of params.csv")
        try:
            m[name] = float(val)
        except ValueError:
            raise SystemExit(f"design: --set {name}: '{val}' is not a number")
        given.append(dict(schema[name], default=val, description="set for the design"))
    for r in given:  # a value outside params.csv's range would design for a testbed the controller refuses
        lo, hi, v = float(schema[r["name"]]["min"]), float(schema[r["name"]]["max"]), m[r["name"]]
        if not lo <= v <= hi:
            raise SystemExit(f"design: {r['name']} = {v:g} is outside params.csv's range [{lo:g}, {hi:g}]")
    cli.writable(a.out, "--out")
    asked = parse_poles(a.poles)
    if asked:
        (auto, _) = automatic(m)
        arms = tuple(asked.get(f"arm{i}", asked.get("arms", auto[0][i - 1] if auto else (100.0, 1.0)))
                     for i in (1, 2))
        w_arms = [w for w, _ in arms]
        payload = asked.get("payload", (min(min(w_arms) / ARMS_OVER_PAYLOAD,
                                            MARGIN * headroom_payload_limit(m, w_arms)[0]), 1.0))
        design, broken = (arms, payload), squeeze_limits(m) + limits(m, arms, payload)
    else:
        design, broken = automatic(m)
    if broken:
        for rule, why in broken:
            print(f"design: {rule}: {why}", file=sys.stderr)
        print("design: no gains written", file=sys.stderr)
        return exits.FAILED
    arms, (wp, zp) = design
    said = (f"arms {arms[0][0]:.4g} rad/s zeta {arms[0][1]:g}" if arms[0] == arms[1] else
            " and ".join(f"arm {i} {w:.4g} rad/s zeta {z:g}" for i, (w, z) in zip((1, 2), arms)))
    gains = gains_of(design)  # eq. 3-40's designed error system
    for k, v in gains.items():
        lo, hi = float(schema[k]["min"]), float(schema[k]["max"])
        if not lo <= v <= hi:
            print(f"design: {k} = {v:.6g} is outside params.csv's range [{lo:g}, {hi:g}]; no gains written",
                  file=sys.stderr)
            return exits.FAILED
    print(f"poles: {said}, payload {wp:.4g} rad/s zeta {zp:g} "
          f"(period {PERIOD * 1e3:g} ms; {'as asked' if asked else 'the fastest the rules allow, margin ' + str(MARGIN)})")
    M, k = m["model.M"], (m["model.k1"], m["model.k2"])
    print(f"  K_pmd {gains['ctl.kpmd']:.6g} 1/s^2, K_vmd {gains['ctl.kvmd']:.6g} 1/s: K_pm = M K_pmd = "
          f"{M * gains['ctl.kpmd']:.4g} N/m (eq. 3-41), the set compliance 1/(M K_pmd) = "
          f"{1e3 / (M * gains['ctl.kpmd']):.4g} mm/N")
    for i in (1, 2):
        W = m[f"model.W{i}"]
        print(f"  arm {i}: K_p{i}d {gains[f'ctl.kp{i}d']:.6g} 1/s^2, K_v{i}d {gains[f'ctl.kv{i}d']:.6g} 1/s: "
              f"K_p{i} = W{i} K_p{i}d - k{i} = {W * gains[f'ctl.kp{i}d'] - k[i - 1]:.5g} N/m (eq. 3-41)")
    if a.out:
        lines = ["# tandem design: gains by pole placement (eq. 3-41) on the model below",
                 "name,unit,default,min,max,description"]
        for r in given:
            if r["name"] not in gains:
                lines.append(",".join(r.get(c) or "" for c in ("name", "unit", "default", "min", "max",
                                                                "description")))
        for k2, v in gains.items():
            s = schema[k2]
            lines.append(f"{k2},{s['unit']},{v:.6g},{s['min']},{s['max']},designed ({said}, "
                         f"payload {wp:.4g} rad/s zeta {zp:g})")
        try:
            with open(a.out, "w") as f:
                f.write("\n".join(lines) + "\n")
        except OSError as e:
            raise SystemExit(f"design: cannot write '{a.out}': {e}")
        print(f"design: wrote {a.out}", file=sys.stderr)
    return exits.OK


def add_parser(sub):
    p = cli.add_parser(sub, "design", __doc__)
    p.add_argument("--params", metavar="CAL.csv", help="the model (a parameter file, e.g. ./tandem calibrate's "
                   "--out); the rest from params.csv's defaults")
    p.add_argument("--poles", nargs="+", metavar="NAME=OMEGA,ZETA", help="payload=OMEGA,ZETA and/or "
                   "arms=OMEGA,ZETA, or each arm's as arm1=, arm2= (rad/s, damping ratio): place these instead")
    p.add_argument("--set", action="append", metavar="NAME=VALUE", help="a value the design takes beside the "
                   "model's (e.g. ctl.f_in, the squeeze it is run at); written to the file with the gains")
    p.add_argument("--out", metavar="GAINS.csv", help="write the model's rows and the gains as a parameter file")
    p.set_defaults(func=run)
