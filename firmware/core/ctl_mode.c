/* The mode machine's table and transitions (ctl_mode.h). */
#include "ctl_mode.h"

#include "ctl_ctrl.h"

/* drives_on, holding, squeezed, follows_plan, may_release, squeeze_ramps, law_writable, faulted */
static const ctl_mode_props_t k_props[CTL_MODE_COUNT] = {
    [CTL_MODE_IDLE] = {false, false, false, false, false, false, true, false},
    [CTL_MODE_APPROACH] = {true, false, false, true, false, false, false, false},
    [CTL_MODE_GRASP] = {true, true, true, true, true, true, false, false},
    [CTL_MODE_HOLD] = {true, true, true, false, true, true, false, false},
    [CTL_MODE_MOVE] = {true, true, true, true, false, true, false, false},
    [CTL_MODE_INSERT] = {true, true, true, true, true, true, false, false},
    [CTL_MODE_RELEASE] = {true, true, true, true, false, false, false, false},
    [CTL_MODE_FAULT] = {false, false, false, false, false, false, true, true},
    [CTL_MODE_SAFE_HOLD] = {true, false, true, false, true, false, false, true},
};

const ctl_mode_props_t *ctl_mode_props(ctl_mode_t m)
{
    return (unsigned)m < CTL_MODE_COUNT ? &k_props[m] : &k_props[CTL_MODE_IDLE];
}

void ctl_mode_enter(ctl_ctrl_state_t *st, ctl_mode_t m)
{
    st->mode = m;
    st->t_mode = num_zero();
}

void ctl_mode_fault(ctl_ctrl_state_t *st, ctl_fault_t f)
{
    if (ctl_mode_props(st->mode)->faulted) {
        return;
    }
    st->fault = f;
    if (ctl_mode_props(st->mode)->holding) {
        /* a held payload is never let go by a fault: both axes hold where they are */
        st->x_hold[0] = st->obs_arm[0].x;
        st->x_hold[1] = st->obs_arm[1].x;
        st->releasing = false;
        ctl_mode_enter(st, CTL_MODE_SAFE_HOLD);
    } else {
        ctl_mode_enter(st, CTL_MODE_FAULT);
    }
}

void ctl_mode_ramp_squeeze(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, num_t from, num_t to)
{
    if (!ctl_traj_plan_move(&st->fin, from, num_sub(to, from), cfg->squeeze_ramp,
                            num_mul(cfg->squeeze_ramp, num_ratio(1, 2)))) {
        ctl_traj_hold(&st->fin, to);
    }
    st->t_fin = num_zero();
    st->n_fin = 0;
}
