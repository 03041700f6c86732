/* The host's requests to the controller: mode changes, moves (checked against
 * the grasp limits along the whole move before anything moves), parameter
 * changes that need a reaction. */
#include <stddef.h>

#include "ctl_ctrl.h"
#include "ctl_ctrl_priv.h"

void ctl_ctrl_enter(ctl_ctrl_state_t *st, ctl_mode_t m)
{
    st->mode = m;
    st->t_mode = num_zero();
}

void ctl_ctrl_fault(ctl_ctrl_state_t *st, ctl_fault_t f)
{
    if (st->mode != CTL_MODE_FAULT) {
        st->fault = f;
        ctl_ctrl_enter(st, CTL_MODE_FAULT);
    }
}

bool ctl_ctrl_holding(ctl_mode_t m)
{
    return m == CTL_MODE_GRASP || m == CTL_MODE_HOLD || m == CTL_MODE_MOVE || m == CTL_MODE_INSERT ||
           m == CTL_MODE_RELEASE;
}

void ctl_ctrl_ramp_fin(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, num_t from, num_t to)
{
    if (!ctl_traj_plan_move(&st->fin, from, num_sub(to, from), cfg->squeeze_ramp,
                            num_mul(cfg->squeeze_ramp, num_ratio(1, 2)))) {
        ctl_traj_hold(&st->fin, to);
    }
    st->t_fin = num_zero();
    st->n_fin = 0;
}

static num_t fin_now(const ctl_ctrl_state_t *st)
{
    ctl_traj_sample_t s;
    ctl_traj_eval(&st->fin, st->t_fin, &s);
    return s.x;
}

static num_t target_now(const ctl_ctrl_state_t *st)
{
    ctl_traj_sample_t s;
    ctl_traj_eval(&st->traj, st->t_traj, &s);
    return s.x;
}

bool ctl_ctrl_request_mode(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, ctl_mode_t mode)
{
    switch (mode) {
    case CTL_MODE_GRASP:
        if (st->mode != CTL_MODE_IDLE) {
            return false;
        }
        ctl_ctrl_enter(st, CTL_MODE_APPROACH);
        st->contact[0] = st->contact[1] = false;
        st->approach_ref[0] = st->obs_arm[0].x;
        st->approach_ref[1] = st->obs_arm[1].x;
        return true;
    case CTL_MODE_RELEASE:
        if (!(st->mode == CTL_MODE_HOLD || st->mode == CTL_MODE_INSERT || st->mode == CTL_MODE_GRASP)) {
            return false;
        }
        ctl_ctrl_ramp_fin(cfg, st, fin_now(st), num_zero());
        ctl_ctrl_enter(st, CTL_MODE_RELEASE);
        return true;
    case CTL_MODE_IDLE:
        st->fault = CTL_FAULT_NONE;
        ctl_ctrl_enter(st, CTL_MODE_IDLE);
        return true;
    default:
        return false;
    }
}

/* worst-case normal forces of both pads for net payload force f_net and
 * feedback allowance fb (N), internal force f_in */
static void pad_forces(const ctl_ctrl_config_t *cfg, num_t f_net, num_t fb, num_t f_in, num_t *n1, num_t *n2)
{
    num_t a = cfg->coop.alpha_ff, afb = cfg->coop.alpha_fb;
    /* F_1 = a F + F_in pushes right (N1 = F_1); F_2 = (1-a) F - F_in (N2 = -F_2) */
    *n1 = num_sub(num_add(num_mul(a, f_net), f_in), num_mul(num_abs(afb), fb));
    *n2 = num_sub(num_sub(f_in, num_mul(num_sub(num_one(), a), f_net)),
                  num_mul(num_abs(num_sub(num_one(), afb)), fb));
}

bool ctl_grasp_check(const ctl_ctrl_config_t *cfg, const ctl_traj_t *traj, num_t f_in, num_t extra_feedback,
                     ctl_grasp_report_t *rep)
{
    num_t weight = num_mul3(cfg->friction_safety, cfg->m_payload, cfg->gravity);
    num_t t = num_zero();
    num_t worst = num_zero();
    rep->limit = CTL_LIMIT_NONE;
    rep->value = rep->required = rep->at_time = num_zero();
    for (;;) {
        ctl_traj_sample_t s;
        ctl_traj_eval(traj, t, &s);
        num_t n1, n2;
        pad_forces(cfg, num_mul(cfg->coop.M, s.a), extra_feedback, f_in, &n1, &n2);
        num_t hold = num_mul(cfg->mu, num_add(num_max(n1, num_zero()), num_max(n2, num_zero())));
        /* shortfalls (N); the largest one names the limit */
        num_t s1 = num_sub(cfg->grasp_margin, n1);
        num_t s2 = num_sub(cfg->grasp_margin, n2);
        num_t s3 = num_sub(weight, hold);
        if (s1 > num_zero() && s1 > worst) {
            worst = s1;
            *rep = (ctl_grasp_report_t){CTL_LIMIT_PAD1_PUSH, n1, cfg->grasp_margin, t};
        }
        if (s2 > num_zero() && s2 > worst) {
            worst = s2;
            *rep = (ctl_grasp_report_t){CTL_LIMIT_PAD2_PUSH, n2, cfg->grasp_margin, t};
        }
        if (s3 > num_zero() && s3 > worst) {
            worst = s3;
            *rep = (ctl_grasp_report_t){CTL_LIMIT_FRICTION, hold, weight, t};
        }
        if (!(t < traj->t_end)) {
            break;
        }
        t = num_add(t, cfg->period);
    }
    return rep->limit == CTL_LIMIT_NONE;
}

bool ctl_ctrl_request_move(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, num_t distance, bool insert,
                           bool step, ctl_grasp_report_t *rep, bool *wrong_state)
{
    *wrong_state = false;
    rep->limit = CTL_LIMIT_NONE;
    if (st->mode != CTL_MODE_HOLD) {
        *wrong_state = true;
        return false;
    }
    num_t x0 = target_now(st);
    ctl_traj_t plan;
    num_t extra = num_zero();
    if (step) {
        ctl_traj_hold(&plan, num_add(x0, distance));
        extra = num_mul(cfg->coop.kpm, num_abs(distance));
    } else if (!ctl_traj_plan_move(&plan, x0, distance, cfg->move_duration, cfg->move_transition)) {
        rep->limit = CTL_LIMIT_PLAN;
        rep->value = cfg->move_transition;
        rep->required = num_mul(cfg->move_duration, num_ratio(1, 2));
        return false;
    }
    num_t f_in = num_min(fin_now(st), st->fin.x_end);
    if (!ctl_grasp_check(cfg, &plan, f_in, extra, rep)) {
        return false;
    }
    st->traj = plan;
    st->t_traj = num_zero();
    st->n_traj = 0;
    if (!step) {
        ctl_ctrl_enter(st, insert ? CTL_MODE_INSERT : CTL_MODE_MOVE);
    }
    return true;
}

void ctl_ctrl_param_changed(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, uint32_t index)
{
    if (index == P_CTL_F_IN && (st->mode == CTL_MODE_HOLD || st->mode == CTL_MODE_MOVE ||
                                st->mode == CTL_MODE_INSERT || st->mode == CTL_MODE_GRASP)) {
        ctl_ctrl_ramp_fin(cfg, st, fin_now(st), cfg->f_in);
    }
}
