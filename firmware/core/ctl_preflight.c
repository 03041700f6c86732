/* The pre-flight check: before a grasp, a move, a step, a squeeze change or
 * an insertion, the controller checks what it is asked for against every
 * limit it knows, along the whole plan, and refuses (naming the limit, the
 * shortfall and when) before anything moves. docs/control-law.md. */
#include <stddef.h>

#include "ctl_preflight.h"

/* the worst breach so far, by its shortfall relative to what the limit asks
 * (short / scale, compared by cross products: no division per sample) */
typedef struct {
    ctl_grasp_report_t *rep;
    num_t short_by, scale;
} breach_t;

/* note a limit: `value` must be >= `required` (at_least) or <= it */
static void limit(breach_t *b, ctl_limit_t which, num_t value, num_t required, bool at_least, num_t t)
{
    num_t short_by = at_least ? num_sub(required, value) : num_sub(value, required);
    if (!(short_by > num_zero())) {
        return;
    }
    num_t scale = num_max(num_abs(required), num_ratio(1, 1000000));
    if (b->rep->limit == CTL_LIMIT_NONE || num_mul(short_by, b->scale) > num_mul(b->short_by, scale)) {
        b->short_by = short_by;
        b->scale = scale;
        *b->rep = (ctl_grasp_report_t){which, value, required, t};
    }
}

/* one instant of a plan: target position x, velocity v, acceleration a (the
 * arms move with the payload), squeeze f_in, worst feedback force fb on top */
static void check_point(const ctl_ctrl_config_t *cfg, num_t x, num_t v, num_t a, num_t f_in, num_t fb,
                        bool fb_steps, bool travel, num_t t, breach_t *b)
{
    const ctl_coop_config_t *cc = &cfg->coop;
    /* the law's share of the payload's inertial force and its overshoot (ctl_law_derive) */
    const num_t f_net = num_mul3(cc->check_gain, cc->M, a);
    const num_t share_ff[2] = {cc->check_share, num_sub(num_one(), cc->check_share)};
    const num_t share_fb[2] = {num_abs(cc->check_share_fb), num_abs(num_sub(num_one(), cc->check_share_fb))};
    /* each pad pushes inward: N_1 = F_1 = a F + F_in, N_2 = -F_2 = F_in - (1 - a) F */
    num_t n_mid[2] = {num_add(num_mul(share_ff[0], f_net), f_in), num_sub(f_in, num_mul(share_ff[1], f_net))};
    num_t n_min[2], n_max[2];
    for (int i = 0; i < 2; ++i) {
        n_min[i] = num_sub(n_mid[i], num_mul(share_fb[i], fb));
        n_max[i] = num_add(n_mid[i], num_mul(share_fb[i], fb));
    }
    limit(b, CTL_LIMIT_PAD1_PUSH, n_min[0], cfg->grasp_margin, true, t);
    limit(b, CTL_LIMIT_PAD2_PUSH, n_min[1], cfg->grasp_margin, true, t);
    const num_t weight = num_mul3(cfg->friction_safety, cfg->m_payload, cfg->gravity);
    const num_t hold = num_mul(cfg->mu, num_add(num_max(n_min[0], num_zero()), num_max(n_min[1], num_zero())));
    limit(b, CTL_LIMIT_FRICTION, hold, weight, true, t);
    for (int i = 0; i < 2; ++i) {
        /* the spring carries the pad force: deflection N_i / k_i */
        limit(b, i == 0 ? CTL_LIMIT_DEFLECTION1 : CTL_LIMIT_DEFLECTION2, num_mul(n_max[i], cc->inv_k[i]),
              cfg->defl_limit, false, t);
        /* the carriage force of eq. 3-29 at its largest: W a + F_i + b v + f_c, and
         * the step a feedback force makes in the hand target (K_pi share fb / k_i) */
        num_t u = num_add(num_add(num_abs(num_mul(cc->W[i], a)), n_max[i]),
                          num_add(num_abs(num_mul(cc->b[i], v)), cc->fc[i]));
        if (fb_steps) {
            u = num_add(u, num_mul(num_abs(cc->kp[i]), num_mul(num_mul(share_fb[i], fb), cc->inv_k[i])));
        }
        limit(b, i == 0 ? CTL_LIMIT_CURRENT1 : CTL_LIMIT_CURRENT2, num_mul(u, cfg->inv_force_per_amp), cfg->current_plan,
              false, t);
    }
    if (travel) {
        limit(b, CTL_LIMIT_TRAVEL, x, cfg->travel_min, true, t);
        limit(b, CTL_LIMIT_TRAVEL, x, cfg->travel_max, false, t);
    }
}

static void clear(ctl_grasp_report_t *rep)
{
    *rep = (ctl_grasp_report_t){CTL_LIMIT_NONE, num_zero(), num_zero(), num_zero()};
}

void ctl_grasp_check_begin(ctl_check_job_t *j, const ctl_traj_t *traj, num_t f_in, num_t extra_feedback,
                           bool feedback_steps)
{
    j->plan = *traj;
    j->f_in = f_in;
    j->extra_feedback = extra_feedback;
    j->feedback_steps = feedback_steps;
    j->t = num_zero();
    j->done = false;
    j->short_by = num_zero();
    j->scale = num_one();
    clear(&j->rep);
}

bool ctl_grasp_check_slice(const ctl_ctrl_config_t *cfg, ctl_check_job_t *j, uint32_t points)
{
    breach_t b = {&j->rep, j->short_by, j->scale};
    for (uint32_t k = 0; k < points && !j->done; ++k) {
        ctl_traj_sample_t s;
        ctl_traj_eval(&j->plan, j->t, &s);
        check_point(cfg, s.x, s.v, s.a, j->f_in, j->extra_feedback, j->feedback_steps, true, j->t, &b);
        if (!(j->t < j->plan.t_end)) {
            j->done = true; /* the plan's end checked too */
        }
        j->t = num_add(j->t, cfg->period);
    }
    j->short_by = b.short_by;
    j->scale = b.scale;
    return j->done;
}

bool ctl_grasp_check(const ctl_ctrl_config_t *cfg, const ctl_traj_t *traj, num_t f_in, num_t extra_feedback,
                     bool feedback_steps, ctl_grasp_report_t *rep)
{
    ctl_check_job_t j;
    ctl_grasp_check_begin(&j, traj, f_in, extra_feedback, feedback_steps);
    while (!ctl_grasp_check_slice(cfg, &j, UINT32_MAX)) {
    }
    *rep = j.rep;
    return rep->limit == CTL_LIMIT_NONE;
}

bool ctl_check_squeeze(const ctl_ctrl_config_t *cfg, num_t f_in, ctl_grasp_report_t *rep)
{
    breach_t b = {rep, num_zero(), num_one()};
    clear(rep);
    check_point(cfg, num_zero(), num_zero(), num_zero(), f_in, num_zero(), false, false, num_zero(), &b);
    return rep->limit == CTL_LIMIT_NONE;
}

num_t ctl_accel_room(const ctl_ctrl_config_t *cfg, num_t f_in, num_t v)
{
    /* check_point with fb = 0 at an acceleration of either sign: pad i's force is f_in +- m_i |a|, m_i its
     * share of the law's inertial force per unit of acceleration; pad i's push and spring bound |a| by
     * (f_in - margin) / m_i and (defl_limit k_i - f_in) / m_i, its axis by its force room less the pad's
     * force, the friction and the viscous force at v, over W_i + m_i (its own mass and the pad's share) */
    const ctl_coop_config_t *cc = &cfg->coop;
    const num_t share[2] = {num_abs(cc->check_share), num_abs(num_sub(num_one(), cc->check_share))};
    const num_t force_room = num_mul(cfg->current_plan, cfg->force_per_amp);
    num_t a = num_from_int(1000000);
    for (int i = 0; i < 2; ++i) {
        const num_t m = num_mul3(cc->check_gain, share[i], cc->M);
        if (m > num_ratio(1, 1000000)) {
            a = num_min(a, num_div(num_sub(f_in, cfg->grasp_margin), m));
            a = num_min(a, num_div(num_sub(num_mul(cfg->defl_limit, cc->k[i]), f_in), m));
        }
        const num_t drive = num_sub(num_sub(num_sub(force_room, f_in), cc->fc[i]), num_abs(num_mul(cc->b[i], v)));
        a = num_min(a, num_div(drive, num_add(cc->W[i], m)));
    }
    return num_max(a, num_zero());
}

void ctl_poles(num_t kp, num_t kv, num_t *slow, num_t *fast)
{
    num_t disc = num_sub(num_mul(kv, kv), num_mul(num_from_int(4), kp));
    if (disc > num_zero()) {
        num_t r = num_sqrt(disc);
        *slow = num_mul(num_sub(kv, r), num_ratio(1, 2));
        *fast = num_mul(num_add(kv, r), num_ratio(1, 2));
    } else {
        *slow = *fast = num_sqrt(kp);
    }
}

bool ctl_check_gains(const ctl_ctrl_config_t *cfg, ctl_grasp_report_t *rep)
{
    const ctl_coop_config_t *cc = &cfg->coop;
    breach_t b = {rep, num_zero(), num_one()};
    clear(rep);
    num_t p_slow, p_fast;
    ctl_poles(cc->kpmd, cc->kvmd, &p_slow, &p_fast);
    /* the payload observer must follow the payload's designed poles and the
     * payload's own mode between its springs, sqrt((k1 + k2) / M) */
    const num_t mode = num_sqrt(num_mul(num_add(cc->k[0], cc->k[1]), cc->inv_M));
    limit(&b, CTL_LIMIT_OBSERVER, cfg->obs_m_pole, num_mul(num_ratio(3, 2), num_max(p_fast, mode)), true, num_zero());
    /* every observer within the sampling rate */
    limit(&b, CTL_LIMIT_SAMPLING, num_mul(cfg->obs_m_pole, cfg->period), num_one(), false, num_zero());
    limit(&b, CTL_LIMIT_SAMPLING, num_mul(cfg->obs_arm_pole, cfg->period), num_one(), false, num_zero());
    for (int i = 0; i < 2; ++i) {
        num_t a_slow, a_fast;
        ctl_poles(cc->kpd[i], cc->kvd[i], &a_slow, &a_fast);
        /* the arms set faster than the payload (the law's premise, thesis 3.6) */
        limit(&b, CTL_LIMIT_ARMS_NOT_FASTER, a_slow, num_mul(num_from_int(2), p_slow), true, num_zero());
        limit(&b, CTL_LIMIT_ARMS_NOT_FASTER, a_slow, p_fast, true, num_zero());
        /* the arm's servo well stiffer than its tip spring: else a payload that
         * stops (a wall, a bump) unloads the other pad before the arm reacts */
        limit(&b, CTL_LIMIT_SPRING_STIFF, num_mul(cc->W[i], cc->kpd[i]), num_mul(num_from_int(5), cc->k[i]), true,
              num_zero());
        /* the spring's own time constant c/k inside 1.5 of the arm's fastest:
         * the law takes the arm's acceleration and jerk in the hand-target
         * derivatives (the viscous terms) from its design, which holds no
         * further (measured: arms settle off their design beyond) */
        limit(&b, CTL_LIMIT_SPRING_VISCOUS, num_mul(num_mul(cc->c[i], cc->inv_k[i]), a_fast), num_ratio(3, 2), false,
              num_zero());
        /* the arm observer faster than the arm, the arm well inside the sampling rate */
        limit(&b, CTL_LIMIT_OBSERVER, cfg->obs_arm_pole, num_mul(num_from_int(2), a_fast), true, num_zero());
        limit(&b, CTL_LIMIT_SAMPLING, num_mul(a_fast, cfg->period), num_ratio(1, 4), false, num_zero());
    }
    /* the rigid law (3.5) drives each carriage as if it held the payload
     * rigidly and closes the payload loop through the springs it ignores:
     * the mode of the carriages against the payload grows (about +20 rad/s
     * on the default testbed, at 11 Hz; docs/laws.md), and the squeeze mode
     * has nothing but the springs' own damping. Refused outright, not by a
     * stability test of the closed loop: with the default gains the mode
     * grows for every spring stiffness in the schema (its growth is set by
     * K_vmd and the masses, not by k), and only a slow, light payload
     * escapes it. */
    if (cc->law == CTL_LAW_RIGID && cfg->law_check) {
        limit(&b, CTL_LIMIT_LAW_UNSTABLE, num_one(), num_zero(), false, num_zero());
    }
    return rep->limit == CTL_LIMIT_NONE;
}
