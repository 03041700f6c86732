/* ctl_ctrl.h - the controller of the two-axis testbed: one pure step over both
 * axes per period. It owns the supervisor (modes), the observers, the
 * trajectory, the grasp check and the servo; the cooperative law itself is
 * ctl_coop. Inputs and outputs are SI values (encoder counts aside); the
 * host's requests (modes, moves, parameter changes) are ctl_plan.c. */
#ifndef CTL_CTRL_H
#define CTL_CTRL_H

#include "ctl_coop.h"
#include "ctl_observer.h"
#include "ctl_params.h"
#include "ctl_traj.h"

typedef enum {
    CTL_MODE_IDLE = 0,
    CTL_MODE_APPROACH = 1,
    CTL_MODE_GRASP = 2,
    CTL_MODE_HOLD = 3,
    CTL_MODE_MOVE = 4,
    CTL_MODE_INSERT = 5,
    CTL_MODE_RELEASE = 6,
    CTL_MODE_FAULT = 7,           /* a fault with no payload held: drives off */
    CTL_MODE_SAFE_HOLD = 8,       /* a fault while holding: both axes hold where they are, squeeze kept */
} ctl_mode_t;

typedef enum {
    CTL_FAULT_NONE = 0,
    CTL_FAULT_PAYLOAD_LOST = 1,   /* the payload sensor no longer sees the payload */
    CTL_FAULT_DEFLECTION = 2,     /* a tip deflection beyond ctl.fault_defl */
    CTL_FAULT_INPUT_TIMEOUT = 3,  /* incomplete input sets for more than ctl.sensor_timeout cycles */
    CTL_FAULT_DRIVE = 4,          /* a drive reports a fault or a command timeout */
    CTL_FAULT_NUMERIC = 5,        /* the float build's command came out NaN or infinite */
} ctl_fault_t;

/* which limit a refused command would break (the pre-flight check) */
/* samples in a row a pad must show contact for the approach to count it */
#define CTL_CONTACT_SAMPLES 10

typedef enum {
    CTL_LIMIT_NONE = 0,
    CTL_LIMIT_PAD1_PUSH = 1,      /* pad 1 would push less than ctl.grasp_margin (N) */
    CTL_LIMIT_PAD2_PUSH = 2,      /* pad 2 would push less than ctl.grasp_margin (N) */
    CTL_LIMIT_FRICTION = 3,       /* mu (N1 + N2) below ctl.friction_safety * m g (N) */
    CTL_LIMIT_PLAN = 4,           /* transition longer than half the duration (s) */
    CTL_LIMIT_DEFLECTION1 = 5,    /* spring 1 beyond min(fault_defl, travel) - margin (m) */
    CTL_LIMIT_DEFLECTION2 = 6,    /* spring 2 likewise (m) */
    CTL_LIMIT_CURRENT1 = 7,       /* axis 1 would need more than the headroom of its current limit (A) */
    CTL_LIMIT_CURRENT2 = 8,       /* axis 2 likewise (A) */
    CTL_LIMIT_TRAVEL = 9,         /* the payload target would leave [travel_min, travel_max] (m) */
    CTL_LIMIT_ARMS_NOT_FASTER = 10, /* an arm's slowest pole not 2x the payload's slowest and above its fastest (rad/s) */
    CTL_LIMIT_OBSERVER = 11,      /* an observer slower than what it must follow (rad/s) */
    CTL_LIMIT_SAMPLING = 12,      /* a designed pole or observer too fast for the period (pole x period) */
    CTL_LIMIT_SPRING_STIFF = 13,  /* an arm's servo stiffness W K_pid not 5x its tip spring's (N/m) */
    CTL_LIMIT_SPRING_VISCOUS = 14, /* a tip spring's c/k beyond 1.5 of its arm's fastest time constants (c/k x pole) */
    CTL_LIMIT_LAW_UNSTABLE = 15,  /* the law (ctl.law) is unstable on elastic tips: the rigid law of 3.5 (docs/laws.md) */
} ctl_limit_t;

typedef struct {
    ctl_coop_config_t coop;
    ctl_obs_config_t obs_m, obs_arm;
    num_t obs_m_pole, obs_arm_pole; /* rad/s */
    num_t period;                 /* s */
    num_t m_per_count;            /* encoder scale */
    num_t force_per_amp, inv_force_per_amp, current_limit;
    num_t f_in, squeeze_ramp, approach_speed, contact_defl, fault_defl;
    num_t approach_accel[2];      /* m/s^2: a pad's inertia deflects its spring by a quarter of contact_defl at most */
    num_t grasp_margin, friction_safety, m_payload, mu, gravity;
    num_t move_duration, move_transition;
    num_t defl_limit;             /* min(fault_defl, spring_travel) - defl_margin: a plan stays inside */
    num_t current_plan;           /* current_headroom * current_limit: a plan stays inside */
    num_t travel_min, travel_max, press_limit;
    uint32_t sensor_timeout;
    bool dob;                     /* disturbance-observer compensation of the arms */
    bool law_check;               /* refuse a law that is unstable on elastic tips (ctl.law_check) */
} ctl_ctrl_config_t;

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

/* instants of a plan the grasp check takes per control cycle: a move's check
 * spans cycles (about 63 for a 1 s move at 1 kHz), so that no cycle overruns
 * on a Cortex-M (docs/control-law.md, BENCHMARKS.md) */
#define CTL_CHECK_POINTS_PER_CYCLE 16u

typedef struct {
    ctl_limit_t limit;
    num_t value;                  /* the worst value met (N) */
    num_t required;               /* what the limit asks for (N) */
    num_t at_time;                /* when along the move (s) */
} ctl_grasp_report_t;

/* a grasp check under way: the plan, what it is checked with, how far it got */
typedef struct {
    bool active, insert, step;    /* a requested move waits for it */
    bool feedback_steps;
    ctl_traj_t plan;
    num_t f_in, extra_feedback;
    num_t t;                      /* the next instant to check */
    bool done;
    num_t short_by, scale;        /* the worst breach so far, relative to its limit */
    ctl_grasp_report_t rep;
} ctl_check_job_t;

typedef struct {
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
} ctl_ctrl_state_t;

/* Build the configuration from parameters (gains by eq. 3-41, observer gains). */
void ctl_ctrl_configure(const ctl_params_t *p, num_t period, ctl_ctrl_config_t *cfg);

/* Power-on state: IDLE, outputs disabled. */
void ctl_ctrl_init(ctl_ctrl_state_t *st);

/* One period: inputs sampled at t_n, outputs to be applied from t_n + period. */
void ctl_ctrl_step(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, const ctl_inputs_t *in, ctl_outputs_t *out);

/* Host mode request: GRASP (from IDLE, after the pre-flight of the squeeze
 * and the gains), RELEASE (from GRASP, HOLD, INSERT, SAFE_HOLD), IDLE (also
 * clears FAULT; never from SAFE_HOLD, which would drop the payload). Returns
 * false when the mode does not allow it (wrong_state) or the pre-flight
 * refuses it (rep names the limit). */
bool ctl_ctrl_request_mode(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, ctl_mode_t mode,
                           ctl_grasp_report_t *rep, bool *wrong_state);

/* true in the modes where the axes follow a plan (APPROACH, GRASP, MOVE,
 * INSERT, RELEASE): a parameter write other than the squeeze waits */
bool ctl_ctrl_moving(ctl_mode_t m);

/* Pre-flight of holding the payload with squeeze f_in at rest: pad pushes,
 * friction, spring deflections, currents. */
bool ctl_check_squeeze(const ctl_ctrl_config_t *cfg, num_t f_in, ctl_grasp_report_t *rep);

/* Pre-flight of the configuration: the designed poles against the period
 * and the observers (arms faster than the payload, observers faster than
 * what they observe, the fastest pole well inside the sampling rate). */
bool ctl_check_gains(const ctl_ctrl_config_t *cfg, ctl_grasp_report_t *rep);

/* The slowest and fastest pole magnitudes (rad/s) of s^2 + kv s + kp (kv, kp > 0). */
void ctl_poles(num_t kp, num_t kv, num_t *slow, num_t *fast);

/* Whether a write of parameter index to the value v (already converted) may
 * happen in the present mode; a squeeze change while holding must pass
 * ctl_check_squeeze. */
bool ctl_ctrl_param_allowed(const ctl_ctrl_config_t *cfg, const ctl_ctrl_state_t *st, uint32_t index, num_t v,
                            ctl_grasp_report_t *rep);

/* Ask for a move (or an insertion) of the payload target by distance over
 * ctl.move_duration, or a step of it (used to disturb the payload from its
 * target). Only in HOLD with no move's check under way (else wrong_state); a
 * plan that cannot be made, or a step that fails its check, fills rep. A step
 * is one instant: checked and taken at once. A move's grasp check starts
 * (st->job.active) and ctl_ctrl_continue_move carries it on, a slice per cycle. */
bool ctl_ctrl_request_move(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, num_t distance, bool insert,
                           bool step, ctl_grasp_report_t *rep, bool *wrong_state);

typedef enum {
    CTL_MOVE_CHECKING = 0, /* the check goes on next cycle */
    CTL_MOVE_STARTED,      /* checked along the whole plan: the target follows it from this cycle */
    CTL_MOVE_REFUSED,      /* a limit would break: rep says which, by how much, when */
    CTL_MOVE_ABANDONED,    /* the mode changed while checking (a fault, a release): nothing moves */
} ctl_move_status_t;

/* One slice (CTL_CHECK_POINTS_PER_CYCLE instants) of a requested move's
 * check, before the cycle's step; the state is untouched unless it starts. */
ctl_move_status_t ctl_ctrl_continue_move(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, ctl_grasp_report_t *rep);

/* The check as slices: begin, then each slice checks up to `points`
 * instants; true once the whole plan is done (j->rep says what broke). */
void ctl_grasp_check_begin(ctl_check_job_t *j, const ctl_traj_t *traj, num_t f_in, num_t extra_feedback,
                           bool feedback_steps);
bool ctl_grasp_check_slice(const ctl_ctrl_config_t *cfg, ctl_check_job_t *j, uint32_t points);

/* Check a planned move, every period along it, with internal force f_in and
 * a worst-case feedback force extra_feedback on top (feedback_steps: it comes
 * at once, as a step of the target makes it, and jumps the hand targets): each pad pushes by at
 * least the margin, friction holds the weight, each spring stays inside its
 * deflection limit, each axis inside its current headroom, the target inside
 * the travel. The worst shortfall names the limit, with its time. */
bool ctl_grasp_check(const ctl_ctrl_config_t *cfg, const ctl_traj_t *traj, num_t f_in, num_t extra_feedback,
                     bool feedback_steps, ctl_grasp_report_t *rep);

/* React to a parameter write: a new ctl.f_in ramps there jerk-continuously. */
void ctl_ctrl_param_changed(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, uint32_t index);

#endif
