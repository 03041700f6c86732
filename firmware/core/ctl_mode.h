/* ctl_mode.h - the controller's modes: how each is entered and left (on the
 * enum), what holds in each (one table, ctl_mode_props), and the two
 * transitions everything else goes through (ctl_mode_enter, ctl_mode_fault).
 * The step (ctl_ctrl.c) and the host's requests (ctl_request.c) change mode
 * only through here; a "set of modes" anywhere is a property of this table. */
#ifndef CTL_MODE_H
#define CTL_MODE_H

#include <stdbool.h>

#include "ctl_num.h"

typedef enum {
    /* IDLE: the drives off, nothing held; the power-on mode. Left by a GRASP
     * request the pre-flight passes (-> APPROACH). Entered at the end of a
     * RELEASE, of SAFE_HOLD's release, or by an IDLE request from any mode
     * where the payload is not squeezed (IDLE, APPROACH, FAULT). */
    CTL_MODE_IDLE = 0,
    /* APPROACH: each pad closes at the approach speed until its spring shows
     * contact; both in contact -> GRASP. An IDLE request -> IDLE; a fault ->
     * FAULT (nothing is held yet). */
    CTL_MODE_APPROACH = 1,
    /* GRASP: the law holds the payload on its stand while the squeeze ramps to
     * ctl.f_in; the ramp's end -> HOLD. RELEASE request -> RELEASE; a fault ->
     * SAFE_HOLD. */
    CTL_MODE_GRASP = 2,
    /* HOLD: the law holds the payload at its target. A checked move -> MOVE, a
     * checked insertion -> INSERT (a step stays in HOLD); RELEASE request ->
     * RELEASE; a fault -> SAFE_HOLD. */
    CTL_MODE_HOLD = 3,
    /* MOVE: the target follows a checked plan; the plan's end -> HOLD. A fault
     * -> SAFE_HOLD; a RELEASE is refused until HOLD. */
    CTL_MODE_MOVE = 4,
    /* INSERT: as MOVE, pressing at most ctl.press_limit on the feedback; stays
     * until RELEASE (-> RELEASE); a fault -> SAFE_HOLD. */
    CTL_MODE_INSERT = 5,
    /* RELEASE: the squeeze ramps out; its end -> IDLE. A fault -> SAFE_HOLD. */
    CTL_MODE_RELEASE = 6,
    /* FAULT: a fault with no payload held: the drives off. Left only by an
     * IDLE request (which clears the fault). */
    CTL_MODE_FAULT = 7,
    /* SAFE_HOLD: a fault while holding: both axes hold where they were, the
     * squeeze kept; never left by another fault, nor by IDLE (that would drop
     * the payload). RELEASE request (the host supports the payload) -> the
     * axes back off, then IDLE. */
    CTL_MODE_SAFE_HOLD = 8,
} ctl_mode_t;

#define CTL_MODE_COUNT 9

typedef enum {
    CTL_FAULT_NONE = 0,
    CTL_FAULT_PAYLOAD_LOST = 1,   /* the payload sensor no longer sees the payload */
    CTL_FAULT_DEFLECTION = 2,     /* a tip deflection beyond ctl.fault_defl */
    CTL_FAULT_INPUT_TIMEOUT = 3,  /* incomplete input sets for more than ctl.sensor_timeout cycles */
    CTL_FAULT_DRIVE = 4,          /* a drive reports a fault or a command timeout */
    CTL_FAULT_NUMERIC = 5,        /* the float build's command came out NaN or infinite */
} ctl_fault_t;

/* what holds in a mode */
typedef struct {
    bool drives_on;     /* the drives are enabled; inputs and drives are supervised (a fault faults) */
    bool holding;       /* the cooperative law holds the payload: a fault goes to SAFE_HOLD, not FAULT */
    bool squeezed;      /* the payload is squeezed (the law's modes and SAFE_HOLD): a squeeze change is checked
                         * first, and IDLE is refused (it would let go) */
    bool follows_plan;  /* the axes follow a plan: parameter writes other than the squeeze wait */
    bool may_release;   /* a RELEASE request is taken */
    bool squeeze_ramps; /* a new ctl.f_in ramps there at once */
    bool law_writable;  /* ctl.law may change (nothing is held: the drives are off) */
    bool faulted;       /* a fault is being handled: another changes nothing (the first reason stays) */
} ctl_mode_props_t;

/* The properties of mode m (IDLE's for a value outside the enum). */
const ctl_mode_props_t *ctl_mode_props(ctl_mode_t m);

/* the controller's configuration (ctl_config.h) and state (ctl_ctrl.h) */
typedef struct ctl_ctrl_config ctl_ctrl_config_t;
typedef struct ctl_ctrl_state ctl_ctrl_state_t;

/* Enter mode m; its clock starts at zero. */
void ctl_mode_enter(ctl_ctrl_state_t *st, ctl_mode_t m);

/* A fault f: SAFE_HOLD where the law holds the payload (both axes hold where
 * they are), else FAULT; nothing once in FAULT or SAFE_HOLD (the first reason
 * stays). */
void ctl_mode_fault(ctl_ctrl_state_t *st, ctl_fault_t f);

/* The squeeze's jerk-continuous ramp from `from` to `to` over ctl.squeeze_ramp
 * (eq. 3-42 profile), as GRASP and RELEASE begin and a squeeze change does. */
void ctl_mode_ramp_squeeze(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, num_t from, num_t to);

#endif
