/* The host's requests to the controller (ctl_request.h): mode changes, moves
 * (checked against the grasp limits along the whole move before anything
 * moves), parameter changes that need a reaction. */
#include "ctl_request.h"

#include <stddef.h>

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

bool ctl_ctrl_request_mode(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, ctl_mode_t mode,
                           ctl_grasp_report_t *rep, bool *wrong_state)
{
    *wrong_state = false;
    rep->limit = CTL_LIMIT_NONE;
    switch (mode) {
    case CTL_MODE_GRASP:
        if (st->mode != CTL_MODE_IDLE) {
            *wrong_state = true;
            return false;
        }
        /* the physical limits of the squeeze first: a squeeze the springs or
         * currents cannot give is refused for that, whatever the gains */
        if (!ctl_check_squeeze(cfg, cfg->f_in, rep) || !ctl_check_gains(cfg, rep)) {
            return false;
        }
        ctl_mode_enter(st, CTL_MODE_APPROACH);
        st->contact[0] = st->contact[1] = false;
        st->contact_n[0] = st->contact_n[1] = 0;
        st->approach_ref[0] = st->obs_arm[0].x;
        st->approach_ref[1] = st->obs_arm[1].x;
        st->approach_v[0] = st->approach_v[1] = num_zero();
        return true;
    case CTL_MODE_RELEASE:
        if (st->mode == CTL_MODE_SAFE_HOLD) {
            /* the host has the payload supported: back off by each spring's deflection */
            for (int i = 0; i < 2; ++i) {
                const num_t out = i == 0 ? num_neg(num_one()) : num_one();
                const num_t back = num_add(num_abs(num_mul(st->F_last[i], cfg->coop.inv_k[i])),
                                           num_mul(num_from_int(2), cfg->contact_defl));
                st->approach_ref[i] = num_add(st->x_hold[i], num_mul(out, back));
            }
            st->releasing = true;
            return true;
        }
        if (!ctl_mode_props(st->mode)->may_release) {
            *wrong_state = true;
            return false;
        }
        ctl_mode_ramp_squeeze(cfg, st, fin_now(st), num_zero());
        ctl_mode_enter(st, CTL_MODE_RELEASE);
        return true;
    case CTL_MODE_IDLE:
        if (ctl_mode_props(st->mode)->squeezed) {
            /* the drives would let go of the payload: RELEASE first */
            *wrong_state = true;
            return false;
        }
        st->fault = CTL_FAULT_NONE;
        ctl_mode_enter(st, CTL_MODE_IDLE);
        return true;
    default:
        *wrong_state = true;
        return false;
    }
}

/* the payload target follows a checked plan from this cycle's step on */
static void follow(ctl_ctrl_state_t *st, const ctl_traj_t *plan)
{
    st->traj = *plan;
    st->t_traj = num_zero();
    st->n_traj = 0;
}

bool ctl_ctrl_request_move(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, num_t distance, bool insert,
                           bool step, ctl_grasp_report_t *rep, bool *wrong_state)
{
    *wrong_state = false;
    rep->limit = CTL_LIMIT_NONE;
    if (st->mode != CTL_MODE_HOLD || st->job.active) {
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
    if (insert) {
        /* pressing: the feedback force can grow up to the press limit anywhere along the way */
        extra = cfg->press_limit;
    }
    num_t f_in = num_min(fin_now(st), st->fin.x_end);
    if (insert && cfg->coop.law == CTL_LAW_VIRTUAL_TARGET) {
        /* the virtual target presses by moving its targets on, and no press limit caps it: should the
         * payload stop at once, the pad behind the motion keeps K_s (d_i - |distance|) = F_in - |distance|
         * / (1/k_i + 1/K_pi) of its push (ctl_laws.c), which must stay above the grasp margin */
        const int i = distance > num_zero() ? 1 : 0;
        const num_t keep = num_sub(f_in, num_div(num_abs(distance), cfg->coop.vt_compliance[i]));
        if (keep < cfg->grasp_margin) {
            *rep = (ctl_grasp_report_t){i ? CTL_LIMIT_PAD2_PUSH : CTL_LIMIT_PAD1_PUSH, keep, cfg->grasp_margin,
                                        num_zero()};
            return false;
        }
    }
    if (step) {
        /* a step is one instant: checked, and taken, at once */
        if (!ctl_grasp_check(cfg, &plan, f_in, extra, true, rep)) {
            return false;
        }
        follow(st, &plan);
        return true;
    }
    /* a move whose end lies outside the travel is refused at once: its check would find that only at
     * the plan's end, after every slice before it */
    const num_t x_end = num_add(x0, distance);
    if (x_end < cfg->travel_min || x_end > cfg->travel_max) {
        const bool low = x_end < cfg->travel_min;
        *rep = (ctl_grasp_report_t){CTL_LIMIT_TRAVEL, x_end, low ? cfg->travel_min : cfg->travel_max,
                                    cfg->move_duration};
        return false;
    }
    ctl_grasp_check_begin(&st->job, &plan, f_in, extra, false);
    st->job.active = true;
    st->job.insert = insert;
    st->job.step = false;
    return true;
}

ctl_move_status_t ctl_ctrl_continue_move(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, ctl_grasp_report_t *rep)
{
    ctl_check_job_t *j = &st->job;
    if (!j->active) {
        return CTL_MOVE_ABANDONED;
    }
    if (st->mode != CTL_MODE_HOLD) {
        j->active = false;
        return CTL_MOVE_ABANDONED;
    }
    if (!ctl_grasp_check_slice(cfg, j, CTL_CHECK_POINTS_PER_CYCLE)) {
        return CTL_MOVE_CHECKING;
    }
    j->active = false;
    *rep = j->rep;
    if (rep->limit != CTL_LIMIT_NONE) {
        return CTL_MOVE_REFUSED;
    }
    follow(st, &j->plan);
    if (!j->step) {
        ctl_mode_enter(st, j->insert ? CTL_MODE_INSERT : CTL_MODE_MOVE);
    }
    return CTL_MOVE_STARTED;
}

bool ctl_ctrl_param_allowed(const ctl_ctrl_config_t *cfg, const ctl_ctrl_state_t *st, uint32_t index, num_t v,
                            ctl_grasp_report_t *rep)
{
    rep->limit = CTL_LIMIT_NONE;
    if (index == P_CTL_F_IN && ctl_mode_props(st->mode)->squeezed) {
        return ctl_check_squeeze(cfg, v, rep);
    }
    return true;
}

void ctl_ctrl_param_changed(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, uint32_t index)
{
    if (index == P_CTL_F_IN && ctl_mode_props(st->mode)->squeeze_ramps) {
        ctl_mode_ramp_squeeze(cfg, st, fin_now(st), cfg->f_in);
    }
}
