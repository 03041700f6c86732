"""A testbed off nominal, for calibration: the plant's truth 10-40 % away from
params.csv's nominal values, the controller's nominal model, and what each
parameter the calibration fits really is on it (from plant.*). Used by the
calibration tests and the calibration benchmark."""
import math

# the testbed as it really is, 10-40 % off params.csv's nominal values ...
TRUTH = {"plant.k1": 1000, "plant.k2": 900, "plant.c1": 2.6, "plant.c2": 1.4, "plant.carriage_mass": 1.12,
         "plant.viscous": 2.6, "plant.coulomb": 1.1, "plant.payload_mass": 0.65}
# ... and the controller on the nominal model (model.* follows plant.* unless set)
NOMINAL = {"model.k1": 800, "model.k2": 1200, "model.c1": 2, "model.c2": 2, "model.W1": 4.7479, "model.W2": 4.7479,
           "model.viscous1": 2, "model.viscous2": 2, "model.coulomb1": 1.5, "model.coulomb2": 1.5, "model.M": 0.6,
           "model.m_payload": 0.5}

# other testbeds the calibration is measured on (model.* following plant.*): soft springs, a heavy payload at
# its own squeeze, stiff springs with little damping on a light payload (its own mode near 26 Hz) with other
# gains and squeeze
TESTBEDS = {"default": {}, "soft": {"plant.k1": 500, "plant.k2": 600},
            "heavy": {"plant.payload_mass": 1.0, "ctl.f_in": 12},
            "stiff-light": {"plant.payload_mass": 0.15, "plant.k1": 2500, "plant.k2": 4000, "plant.c1": 1,
                            "plant.c2": 3, "ctl.kpmd": 2500, "ctl.kvmd": 100, "ctl.kp1d": 40000, "ctl.kv1d": 400,
                            "ctl.kp2d": 40000, "ctl.kv2d": 400, "ctl.f_in": 4, "ctl.alloc": 0.6}}
# the precision a calibration from a designed recording is held to (docs/calibration.md; tandem_calibrate's own)
HELD_TO = {"k": 0.005, "W": 0.02, "M": 0.02, "c": 0.05, "viscous": 0.05, "coulomb": 0.10}


def sets(d):
    return [a for k, v in d.items() for a in ("--set", f"{k}={v}")]


def truth_values(p=None, base=None):
    """What each fitted parameter really is on a testbed (from plant.*): the
    TRUTH one (or `base` over params.csv's defaults) with p's changes:
    W = m_c + J / r^2, r = lead / 2 pi; M = payload + both pads."""
    from tandem_tools import paramcsv
    q = dict(paramcsv.defaults(), **(TRUTH if base is None else base), **(p or {}))
    r = q["plant.lead"] / (2 * math.pi)
    W = q["plant.carriage_mass"] + q["plant.rotor_inertia"] / r ** 2
    return {"model.W1": W, "model.W2": W, "model.k1": q["plant.k1"], "model.k2": q["plant.k2"],
            "model.c1": q["plant.c1"], "model.c2": q["plant.c2"], "model.viscous1": q["plant.viscous"],
            "model.viscous2": q["plant.viscous"], "model.coulomb1": q["plant.coulomb"],
            "model.coulomb2": q["plant.coulomb"], "model.M": q["plant.payload_mass"] + 2 * q["plant.pad_mass"]}
