"""The picture of a run an engineer wants first, from its LCM log: the payload
against its target and the tracking error, the spring forces against their
targets and the internal force against the set squeeze, the pad normal
forces against what friction needs to hold the weight, the motor currents
against their limit; the controller's modes (from its heartbeat on the bus)
as bands behind every panel. Units on every axis. The controller's own trace
(TANDEM_CTL: targets) is drawn where the log has it. A bench's log (from
./tandem can2lcm: no truth, only the bus) gets the picture the bus gives:
positions, the controller's payload error and spring forces (telemetry),
deflections, currents commanded and reported."""
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from tandem_tools import canlog, lcmlog  # noqa: E402

MODE_COLORS = {"APPROACH": "#e8f0ff", "GRASP": "#d8e8ff", "HOLD": "#f2f2f2", "MOVE": "#e6f6e6", "INSERT": "#fff0d8",
               "RELEASE": "#f6e6f6", "FAULT": "#ffd8d8", "SAFE_HOLD": "#ffe8c0"}


def modes(frames, db):
    """[(t0, t1, name)] from the controller's heartbeats (HB_CTRL) on the bus"""
    hb = db.get_message_by_name("HB_CTRL")
    seen = []
    for f in frames:
        if f.dir == 1 and f.id == hb.frame_id:
            name = str(hb.decode(bytes(f.data[:f.dlc]))["state"])
            if not seen or seen[-1][1] != name:
                seen.append((f.utime * 1e-6, name))
    end = frames[-1].utime * 1e-6 if frames else 0.0
    return [(t, seen[k + 1][0] if k + 1 < len(seen) else end, n) for k, (t, n) in enumerate(seen)]


def shares(p):
    a = p["model.k1"] / (p["model.k1"] + p["model.k2"]) if p["ctl.alloc"] < 0 else p["ctl.alloc"]
    return a


def plot(log_path, out_png, title=None):
    db = canlog.dbc()
    msgs, _ = lcmlog.read(log_path)  # damaged events left out (the caller says where: log.py's read_rows)
    if "TANDEM_TRUTH" not in msgs and "TANDEM_BUS" in msgs:
        return plot_bus(msgs, out_png, title or str(log_path), modes(msgs.get("TANDEM_CAN", []), db))
    if "TANDEM_TRUTH" not in msgs:
        raise ValueError(f"'{log_path}' has neither TANDEM_TRUTH nor TANDEM_BUS: not a HIL run's log, nor a bench's "
                         "(./tandem can2lcm)")
    p = dict(zip(msgs["TANDEM_PARAMS"][0].names, msgs["TANDEM_PARAMS"][0].values)) if "TANDEM_PARAMS" in msgs else {}
    tr = lcmlog.table(msgs["TANDEM_TRUTH"])
    t = tr["utime"] * 1e-6
    ctl = lcmlog.table(msgs.get("TANDEM_CTL", []))
    tc = ctl["utime"] * 1e-6 if ctl else None
    bands = modes(msgs.get("TANDEM_CAN", []), db)

    fig, ax = panels(5, bands)

    ax[0].plot(t, tr["x_m"] * 1e3, label="payload x_m (truth)")
    if ctl:
        ax[0].plot(tc, ctl["x_md"] * 1e3, "--", label="target x_md (controller)")
    ax[0].set_ylabel("position [mm]")
    ax[0].legend(loc="best", fontsize=8)

    if ctl:
        x_md = np.interp(t, tc, ctl["x_md"])
        ax[1].plot(t, (x_md - tr["x_m"]) * 1e6, color="C3")
        ax[1].set_ylabel("x_md - x_m [um]")
    else:
        ax[1].text(0.5, 0.5, "no controller trace in this log (tandem_hil run --trace)", ha="center",
                   transform=ax[1].transAxes)
        ax[1].set_ylabel("tracking error")

    ax[2].plot(t, tr["f1"], label="spring 1 force F1")
    ax[2].plot(t, tr["f2"], label="spring 2 force F2")
    if p:
        a = shares(p)
        ax[2].plot(t, (1 - a) * tr["f1"] - a * tr["f2"], color="k", lw=1, label="internal force (1-a)F1 - aF2")
        ax[2].axhline(p.get("ctl.f_in", 0), color="k", ls=":", lw=1, label="ctl.f_in")
    if ctl:
        ax[2].plot(tc, ctl["f1d"], "--", lw=0.8, label="F1d (controller)")
        ax[2].plot(tc, ctl["f2d"], "--", lw=0.8, label="F2d (controller)")
    ax[2].set_ylabel("force [N]")
    ax[2].legend(loc="best", fontsize=7, ncol=3)

    ax[3].plot(t, tr["n1"], label="pad 1 normal force")
    ax[3].plot(t, tr["n2"], label="pad 2 normal force")
    if p:
        need = p["plant.payload_mass"] * p["plant.gravity"] / (2 * p["plant.mu"])
        ax[3].axhline(need, color="C3", ls="--", lw=1, label="friction holds the weight above this (each pad)")
    ax[3].set_ylabel("normal force [N]")
    ax[3].legend(loc="best", fontsize=7)

    ax[4].plot(t, tr["i1"], label="motor 1")
    ax[4].plot(t, tr["i2"], label="motor 2")
    if p:
        lim = p["plant.current_limit"]
        for s in (1, -1):
            ax[4].axhline(s * lim, color="C3", ls="--", lw=1, label="current limit" if s > 0 else None)
    ax[4].set_ylabel("current [A]")
    ax[4].set_xlabel("t [s]")
    ax[4].legend(loc="best", fontsize=7)

    return save(fig, out_png, title or str(log_path))


def panels(n, bands):
    """n panels over one time axis, the modes as bands behind each, named on the first"""
    fig, ax = plt.subplots(n, 1, figsize=(11, 2.6 * n), sharex=True)
    for a in ax:
        for t0, t1, name in bands:
            a.axvspan(t0, t1, color=MODE_COLORS.get(name, "white"), lw=0, zorder=0)
    for t0, _, name in bands:
        ax[0].annotate(name, (t0, 1.0), xycoords=("data", "axes fraction"), fontsize=7, va="bottom", rotation=0)
    return fig, ax


def save(fig, out_png, title):
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(out_png, dpi=90)
    plt.close(fig)
    return out_png


def plot_bus(msgs, out_png, title, bands):
    """the picture of a bench run from the bus alone (TANDEM_BUS)"""
    b = lcmlog.table(msgs["TANDEM_BUS"])
    t = b["utime"] * 1e-6
    fig, ax = panels(5, bands)
    ax[0].plot(t, b["payload_pos"] * 1e3, label="payload (SENSORS)")
    ax[0].plot(t, b["x1"] * 1e3, lw=0.8, label="hand 1 (encoder)")
    ax[0].plot(t, b["x2"] * 1e3, lw=0.8, label="hand 2 (encoder)")
    ax[0].set_ylabel("position [mm]")
    ax[0].legend(loc="best", fontsize=8)
    ax[1].step(t, b["payload_err"] * 1e6, where="post", color="C3")
    ax[1].set_ylabel("payload error [um]\n(TELEMETRY, 100 Hz)")
    ax[2].step(t, b["f1"], where="post", label="spring 1 force F1")
    ax[2].step(t, b["f2"], where="post", label="spring 2 force F2")
    ax[2].set_ylabel("force [N]\n(TELEMETRY)")
    ax[2].legend(loc="best", fontsize=7)
    ax[3].plot(t, b["defl1"] * 1e3, label="spring 1 deflection")
    ax[3].plot(t, b["defl2"] * 1e3, label="spring 2 deflection")
    ax[3].set_ylabel("deflection [mm]")
    ax[3].legend(loc="best", fontsize=7)
    for k in (1, 2):
        ax[4].plot(t, b[f"cmd_i{k}"], lw=0.8, label=f"drive {k} commanded (DRIVE_CMD)")
        ax[4].plot(t, b[f"i{k}"], "--", lw=0.8, label=f"drive {k} reported (DRIVE{k}_FB)")
    ax[4].set_ylabel("current [A]")
    ax[4].set_xlabel("t [s] (bus time)")
    ax[4].legend(loc="best", fontsize=7, ncol=2)
    return save(fig, out_png, title + " (from the bus)")
