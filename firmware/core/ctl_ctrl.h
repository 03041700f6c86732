/* ctl_ctrl.h - the controller of the two-axis testbed: its state and one pure
 * step over both axes per period (ctl_ctrl.c: sense, supervise, estimate,
 * act in the mode, servo). Its configuration is ctl_config.h, its modes
 * ctl_mode.h, the pre-flight ctl_preflight.h, the host's requests (modes,
 * moves, parameter changes) ctl_request.h; the cooperative law itself is
 * ctl_coop. Inputs and outputs are SI values (encoder counts aside). */
#ifndef CTL_CTRL_H
#define CTL_CTRL_H

#include "ctl_config.h"
#include "ctl_mode.h"
#include "ctl_observer.h"
#include "ctl_preflight.h"
#include "ctl_traj.h"

/* samples in a row a pad must show contact for the approach to count it */
#define CTL_CONTACT_SAMPLES 10

/* one cycle's inputs, in SI units: the app unpacks the frames and converts
 * the wire's scaled integers (the DBC's scalings stay at that boundary) */
typedef struct {
    int32_t enc[2];               /* 24-bit encoder counts (wrapping) */
    bool drive_timeout[2];        /* the drive disabled itself (command timeout) */
    bool drive_fault[2];          /* the drive reports a fault */
    num_t defl[2];                /* tip deflections x_i - x_m [m] */
    num_t xm;                     /* payload position [m] */
    bool payload_present;         /* the payload sensor sees the payload */
    bool fresh_drive[2];          /* drive i's feedback arrived this cycle */
    bool fresh_sensors;           /* the sensor frame arrived this cycle */
} ctl_inputs_t;

typedef struct {
    num_t current[2];             /* current set-points [A], within the limit (0 when disabled) */
    bool enable[2];
    bool saturated[2];            /* the law asked for more than the limit */
} ctl_outputs_t;

/* everything telemetry reports, refreshed every step */
typedef struct {
    ctl_traj_sample_t target, f_in;
    num_t xm, vm, am, wm;         /* payload estimate (predicted to the next sample) */
    num_t x[2], v[2];             /* hand estimates */
    ctl_coop_out_t law;
    num_t u_applied[2];
} ctl_ctrl_tel_t;

struct ctl_ctrl_state {
    ctl_mode_t mode;
    ctl_fault_t fault;
    uint32_t cycle;
    uint32_t missing_inputs;
    bool have_enc;
    int32_t enc_last[2];
    int32_t pos_counts[2];        /* unwrapped encoder position */
    ctl_obs_state_t obs_m, obs_arm[2];
    num_t t_mode;                 /* time since the current mode began */
    num_t t_traj;                 /* trajectory clock (n_traj periods) */
    uint32_t n_traj, n_fin;
    ctl_traj_t traj;              /* payload target */
    num_t t_fin;
    ctl_traj_t fin;               /* internal force profile */
    num_t approach_ref[2];
    num_t approach_v[2];          /* each pad's closing speed, ramping up at approach_accel */
    bool contact[2];
    uint16_t contact_n[2];        /* samples in a row with evidence of contact */
    num_t u_prev[2];              /* force actually applied over the coming period */
    num_t ad_prev[2];             /* last hand target accelerations */
    num_t F_last[2];              /* last spring forces measured (rides through a lost sensor frame) */
    num_t x_hold[2];              /* SAFE_HOLD: where each axis holds */
    bool releasing;               /* SAFE_HOLD: RELEASE requested, the squeeze ramps out */
    bool restart;                 /* a non-finite command: the estimates start over from the next measurement */
    ctl_check_job_t job;          /* a requested move's grasp check, a slice per cycle */
    ctl_ctrl_tel_t tel;
};

/* Power-on state: IDLE, outputs disabled. */
void ctl_ctrl_init(ctl_ctrl_state_t *st);

/* One period: inputs sampled at t_n, outputs to be applied from t_n + period. */
void ctl_ctrl_step(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, const ctl_inputs_t *in, ctl_outputs_t *out);

#endif
