/* ctl_preflight.h - the pre-flight check: before a grasp, a move, a step, a
 * squeeze change or an insertion, what is asked for is checked against every
 * limit the controller knows, along the whole plan (docs/control-law.md). */
#ifndef CTL_PREFLIGHT_H
#define CTL_PREFLIGHT_H

#include "ctl_config.h"
#include "ctl_traj.h"

/* which limit a refused command would break */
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

/* Pre-flight of holding the payload with squeeze f_in at rest: pad pushes,
 * friction, spring deflections, currents. */
bool ctl_check_squeeze(const ctl_ctrl_config_t *cfg, num_t f_in, ctl_grasp_report_t *rep);

/* Pre-flight of the configuration: the designed poles against the period
 * and the observers (arms faster than the payload, observers faster than
 * what they observe, the fastest pole well inside the sampling rate). */
bool ctl_check_gains(const ctl_ctrl_config_t *cfg, ctl_grasp_report_t *rep);

/* The largest acceleration (m/s^2, either sign) of the held payload, at speeds
 * up to v, that a plan's check takes with squeeze f_in and no feedback force:
 * each pad still pushing by the margin, each spring inside the deflection
 * limit, each axis inside its current headroom (ctl_grasp_check's limits,
 * friction aside, solved for the acceleration). The HIL sizes its moves by
 * it; 0 where not even rest fits. */
num_t ctl_accel_room(const ctl_ctrl_config_t *cfg, num_t f_in, num_t v);

/* The slowest and fastest pole magnitudes (rad/s) of s^2 + kv s + kp (kv, kp > 0). */
void ctl_poles(num_t kp, num_t kv, num_t *slow, num_t *fast);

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

#endif
