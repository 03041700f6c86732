"""The theory the figures are held against, written here again from the thesis
(equation numbers) and docs/, independently of the code under test: numpy and
scipy, the run's parameters and the plant's truth in its log.

Also the readers the tests share: scenario tolerances from the .scn files (one
copy of each tolerance) and a run's log as arrays."""
from pathlib import Path

import cantools
import numpy as np
from scipy.linalg import expm

ROOT = Path(__file__).resolve().parents[2]
DBC = cantools.database.load_file(str(ROOT / "firmware" / "proto" / "tandem.dbc"))
PERIOD = DBC.get_message_by_name("SYNC").cycle_time * 1e-3


# ---------------------------------------------------------------- responses

def settling_time(r, dt=PERIOD, band=0.02, tail=1):
    """Time after which |r - r_final| stays within band * max|r - r_final|
    (r_final: the mean of the last `tail` samples)."""
    r = np.asarray(r, float)
    dev = np.abs(r - r[-tail:].mean())
    over = np.nonzero(dev > band * dev.max())[0]
    return (over[-1] + 1) * dt if len(over) else 0.0


def settling_time_abs(r, band, centre=0.0, dt=PERIOD):
    """Time after which |r - centre| stays within the absolute `band`."""
    over = np.nonzero(np.abs(np.asarray(r, float) - centre) > band)[0]
    return (over[-1] + 1) * dt if len(over) else 0.0


def smooth(v, width):
    """Centred moving average over `width` samples, shorter at the ends."""
    v = np.asarray(v, float)
    n, h = len(v), width // 2
    c = np.concatenate([[0.0], np.cumsum(v)])
    lo = np.maximum(0, np.arange(n) - h)
    hi = np.minimum(n - 1, np.arange(n) + h)
    return (c[hi + 1] - c[lo]) / (hi - lo + 1)


def designed_linear(x0, n, M, kpmd, kvmd, kpd, kvd, k, dt=PERIOD):
    """The designed error system on one axis (eq. 3-39 with the blocks of
    3-40), solved exactly by the matrix exponential:
        e_i'' = -K_vid e_i' - K_pid e_i,  e'' = -K_vmd e' - K_pmd e + sum k_i e_i / M.
    x0 = [e, e', e1, e1', e2, e2']; returns n samples (n x 6), x0 first."""
    A = np.zeros((6, 6))
    A[0, 1] = 1
    A[1, :] = [-kpmd, -kvmd, k[0] / M, 0, k[1] / M, 0]
    for i in range(2):
        j = 2 + 2 * i
        A[j, j + 1] = 1
        A[j + 1, j:j + 2] = [-kpd[i], -kvd[i]]
    step = expm(A * dt)
    out = np.empty((n, 6))
    x = np.asarray(x0, float)
    for m in range(n):
        out[m] = x
        x = step @ x
    return out


def planar_A(phi):
    """A(phi) of eq. 3-26 for the planar task: x, y turned by phi, phi unchanged."""
    c, s = np.cos(phi), np.sin(phi)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def designed_planar(d, n, M, K, kpmd, kvmd, kpd=1e4, kvd=200.0):
    """The planar designed error system (eq. 3-39/3-40):
    e'' = -Kvmd e' - Kpmd e + M^-1 sum A K A^T e_i ; e_i'' = -Kvd e_i' - Kpd e_i,
    from a run's errors and rates at t = 0 (d: its CSV columns), A along the
    recorded object angle, by semi-implicit Euler at 10 us."""
    g = lambda k: np.array([d[f"{k}{c}"][0] for c in ("x", "y", "phi")])
    e, de = g("e"), g("de")
    ei, dei = [g("e1"), g("e2")], [g("de1"), g("de2")]
    out = np.zeros((n, 3, 3))
    h, sub = 1e-5, 100
    Mi = np.linalg.inv(M)
    for k in range(n):
        out[k] = [e, ei[0], ei[1]]
        Ak = planar_A(d["phim"][k])
        AKA = Ak @ K @ Ak.T
        for _ in range(sub):
            coupling = AKA @ (ei[0] + ei[1])
            for i in range(2):
                dei[i] = dei[i] + h * (-kvd * dei[i] - kpd * ei[i])
                ei[i] = ei[i] + h * dei[i]
            de = de + h * (-kvmd @ de - kpmd @ e + Mi @ coupling)
            e = e + h * de
    return out


# ---------------------------------------------------------------- the law on the testbed

def shares(p):
    """Arm 1's shares of the net force (3.4; eq. 3-12/3-13 for the feedback
    part): ctl.alloc < 0 is stiffness-proportional, ctl.alloc_fb < -1.5 the same
    as the feedforward share."""
    a = p["model.k1"] / (p["model.k1"] + p["model.k2"]) if p["ctl.alloc"] < 0 else p["ctl.alloc"]
    return a, (a if p["ctl.alloc_fb"] < -1.5 else p["ctl.alloc_fb"])


def true_M(p):
    """The mass the law means, as the testbed really is: payload and both pads."""
    return p["plant.payload_mass"] + 2 * p["plant.pad_mass"]


def internal_force(p, f1, f2):
    """F_in = (1 - a) F_1 - a F_2 of the spring forces on the payload."""
    a, _ = shares(p)
    return (1 - a) * np.asarray(f1) - a * np.asarray(f2)


def arm_errors(p, tr, x_md, v_md, a_md, f_in):
    """e_i = x_id - x_i with the hand targets of eq. 3-27 on the true springs (viscous term of 3-28
    with the sign of 3-32, the erratum), the net force of eq. 3-30 on the true
    payload error and gains by eq. 3-41 (K_pm = M K_pmd, K_vm = M K_vmd)."""
    M = true_M(p)
    a_ff, a_fb = shares(p)
    e, de = x_md - tr["x_m"], v_md - tr["v_m"]
    ff, fb = M * a_md, M * p["ctl.kpmd"] * e + M * p["ctl.kvmd"] * de
    F = [a_ff * ff + a_fb * fb + f_in, (1 - a_ff) * ff + (1 - a_fb) * fb - f_in]
    out = []
    for i, (k, c) in enumerate(((p["plant.k1"], p["plant.c1"]), (p["plant.k2"], p["plant.c2"]))):
        x_id = tr["x_m"] + (F[i] - c * (tr[f"v{i + 1}"] - tr["v_m"])) / k
        out.append(x_id - tr[f"x{i + 1}"])
    return out


def blend(t, T, V1, V2):
    """Position along one blend of half-width T from velocity V1 to V2, t from
    the blend's centre, 0 at its start (the printed formulas of 3.7.2 with
    alpha = 4 (V2 - V1) / T^3: eq. 3-42 prints the opposite sign, which would
    end at 2 V1 - V2)."""
    a = 4 * (V2 - V1) / T ** 3
    t = np.asarray(t, float)
    return np.where(t < -T / 2, a * (t + T) ** 4 / 24 + V1 * (t + T),
                    np.where(t <= T / 2,
                             -a * t ** 4 / 24 + a * T * T / 8 * (t + T / 2) ** 2 + V1 * (t + T) + a * T ** 4 / 192,
                             a * (t - T) ** 4 / 24 + a * T ** 3 / 4 * t + V1 * (t + T)))


def move(t, distance, duration, transition):
    """A rest-to-rest move from 0 (t < 0) to `distance` (t >= duration): blends
    of `transition` at both ends joined by a line at V = D / (duration - transition)."""
    t = np.asarray(t, float)
    T = transition / 2
    V = distance / (duration - transition)
    x1 = blend(T, T, 0, V)  # end of the first blend
    x2 = x1 + V * (duration - 2 * transition)  # start of the second
    return np.where(t < 0, 0.0,
                    np.where(t < transition, blend(t - T, T, 0, V),
                             np.where(t < duration - transition, x1 + V * (t - transition),
                                      np.where(t < duration, x2 + blend(t - (duration - T), T, V, 0), distance))))


# ---------------------------------------------------------------- scenarios and logs

def scenario_checks(name):
    """The check.* tolerances of hil/scenarios/NAME.scn."""
    out = {}
    for line in (ROOT / "hil" / "scenarios" / f"{name}.scn").read_text().splitlines():
        line = line.split("#")[0].strip()
        if line.startswith("check.") and "=" in line:
            k, v = line.split("=", 1)
            out[k.strip()[6:]] = float(v)
    return out


class RunLog:
    """A run's log: parameters, the plant's truth as arrays (sample k is the
    state after cycle k), the host commands the HIL sent by cycle, events."""

    def __init__(self, path):
        from tandem_tools import lcmlog
        msgs, _ = lcmlog.read(path)
        pm = msgs["TANDEM_PARAMS"][0]
        self.p = dict(zip(pm.names, pm.values))
        self.truth = lcmlog.table(msgs["TANDEM_TRUTH"])
        self.events = [(e.utime, e.kind, e.text) for e in msgs.get("TANDEM_EVENT", [])]
        self.frames = msgs["TANDEM_CAN"]
        period_us = round(PERIOD * 1e6)
        self.commands = []  # (cycle sent, opcode name, decoded)
        self.accepted = []  # (cycle of the controller's OK reply, opcode name, decoded command)
        cmd, reply = DBC.get_message_by_name("HOST_CMD"), DBC.get_message_by_name("HOST_REPLY")
        waiting = {}
        for f in self.frames:
            if f.dir == 0 and f.id == cmd.frame_id:
                d = cmd.decode(bytes(f.data[:f.dlc]))
                self.commands.append((f.utime // period_us, str(d["opcode"]), d))
                waiting[d["seq"]] = d
            elif f.dir == 1 and f.id == reply.frame_id:
                r = reply.decode(bytes(f.data[:f.dlc]))
                if r["seq"] in waiting and str(r["status"]) == "OK":
                    d = waiting.pop(r["seq"])
                    self.accepted.append((f.utime // period_us, str(d["opcode"]), d))

    def command_cycle(self, opcode):
        return next(c for c, op, _ in self.commands if op == opcode)

    def event_cycle(self, text):
        return next(u for u, _, t in self.events if text in t) // round(PERIOD * 1e6)

    def controller_frames(self, name):
        """The controller's frames of one DBC message, decoded, with their cycle."""
        m = DBC.get_message_by_name(name)
        period_us = round(PERIOD * 1e6)
        return [(f.utime // period_us, m.decode(bytes(f.data[:f.dlc])))
                for f in self.frames if f.dir == 1 and f.id == m.frame_id]

    def rest_position(self, cycle):
        """Where the payload rested over the 100 samples before `cycle`."""
        return self.truth["x_m"][cycle - 100:cycle].mean()
