/* The controller's configuration from its parameters: the law's gains
 * (eq. 3-41), the allocation, the observers, the limits the pre-flight
 * checks against. */
#include "ctl_config.h"
#include "ctl_preflight.h"

static num_t P(const ctl_params_t *p, ctl_param_id_t id) { return p->v[id]; }

void ctl_ctrl_configure(const ctl_params_t *p, num_t period, ctl_ctrl_config_t *cfg)
{
    ctl_coop_config_t *c = &cfg->coop;
    c->M = P(p, P_MODEL_M);
    c->W[0] = P(p, P_MODEL_W1);
    c->W[1] = P(p, P_MODEL_W2);
    c->k[0] = P(p, P_MODEL_K1);
    c->k[1] = P(p, P_MODEL_K2);
    c->c[0] = P(p, P_MODEL_C1);
    c->c[1] = P(p, P_MODEL_C2);
    c->b[0] = P(p, P_MODEL_VISCOUS1);
    c->b[1] = P(p, P_MODEL_VISCOUS2);
    c->fc[0] = P(p, P_MODEL_COULOMB1);
    c->fc[1] = P(p, P_MODEL_COULOMB2);
    c->vel_eps = P(p, P_CTL_VEL_EPS);
    c->dt = period;
    c->friction_comp = P(p, P_CTL_FRICTION_COMP) > num_ratio(1, 2);
    c->kpmd = P(p, P_CTL_KPMD);
    c->kvmd = P(p, P_CTL_KVMD);
    c->kpd[0] = P(p, P_CTL_KP1D);
    c->kvd[0] = P(p, P_CTL_KV1D);
    c->kpd[1] = P(p, P_CTL_KP2D);
    c->kvd[1] = P(p, P_CTL_KV2D);
    ctl_alloc_shares(P(p, P_CTL_ALLOC), P(p, P_CTL_ALLOC_FB), c->k[0], c->k[1], &c->alpha_ff, &c->alpha_fb);
    c->law = (ctl_law_t)num_to_int(P(p, P_CTL_LAW)); /* an integer in [0, CTL_LAW_COUNT) by the schema and the write check */
    ctl_law_derive(c);

    /* observer poles: as set, or (0) derived from what they observe: the
     * payload's observer 4x its fastest designed pole and 2x its mode between
     * the springs, the arms' 3x their fastest pole (at least 120 and 600 rad/s) */
    num_t p_slow, p_fast, a_fast = num_zero();
    ctl_poles(c->kpmd, c->kvmd, &p_slow, &p_fast);
    for (int i = 0; i < 2; ++i) {
        num_t s, f;
        ctl_poles(c->kpd[i], c->kvd[i], &s, &f);
        a_fast = num_max(a_fast, f);
    }
    const num_t mode = num_sqrt(num_mul(num_add(c->k[0], c->k[1]), c->inv_M));
    cfg->obs_m_pole = P(p, P_CTL_OBS_POLE);
    if (!(cfg->obs_m_pole > num_zero())) {
        cfg->obs_m_pole = num_max(num_from_int(120), num_max(num_mul(num_from_int(4), p_fast), num_mul(num_from_int(2), mode)));
    }
    cfg->obs_arm_pole = P(p, P_CTL_ARM_OBS_POLE);
    if (!(cfg->obs_arm_pole > num_zero())) {
        cfg->obs_arm_pole = num_max(num_from_int(600), num_mul(num_from_int(3), a_fast));
    }
    ctl_obs_configure(&cfg->obs_m, cfg->obs_m_pole, period);
    ctl_obs_configure(&cfg->obs_arm, cfg->obs_arm_pole, period);
    cfg->period = period;
    cfg->m_per_count = P(p, P_MODEL_ENC_M_PER_COUNT);
    cfg->force_per_amp = P(p, P_MODEL_FORCE_PER_AMP);
    cfg->inv_force_per_amp = num_div(num_one(), cfg->force_per_amp);
    cfg->current_limit = P(p, P_MODEL_CURRENT_LIMIT);
    cfg->f_in = P(p, P_CTL_F_IN);
    cfg->squeeze_ramp = P(p, P_CTL_SQUEEZE_RAMP);
    cfg->approach_speed = P(p, P_CTL_APPROACH_SPEED);
    cfg->contact_defl = P(p, P_CTL_CONTACT_DEFL);
    cfg->fault_defl = P(p, P_CTL_FAULT_DEFL);
    cfg->grasp_margin = P(p, P_CTL_GRASP_MARGIN);
    cfg->friction_safety = P(p, P_CTL_FRICTION_SAFETY);
    cfg->m_payload = P(p, P_MODEL_M_PAYLOAD);
    /* a pad (mass m_pad = (M - m_payload) / 2) on its spring accelerated at a
     * deflects it by m_pad a / k_i: a quarter of the contact threshold at most,
     * so that neither the lag nor the ringing it leaves counts as contact */
    {
        const num_t m_pad = num_mul(num_sub(cfg->coop.M, cfg->m_payload), num_ratio(1, 2));
        for (int i = 0; i < 2; ++i) {
            cfg->approach_accel[i] = m_pad > num_ratio(1, 1000)
                                         ? num_div(num_mul3(cfg->coop.k[i], cfg->contact_defl, num_ratio(1, 4)), m_pad)
                                         : num_from_int(1000);
        }
    }
    cfg->mu = P(p, P_MODEL_MU);
    cfg->gravity = P(p, P_MODEL_GRAVITY);
    cfg->move_duration = P(p, P_CTL_MOVE_DURATION);
    cfg->move_transition = P(p, P_CTL_MOVE_TRANSITION);
    cfg->sensor_timeout = (uint32_t)num_to_int(P(p, P_CTL_SENSOR_TIMEOUT));
    cfg->dob = P(p, P_CTL_DOB) > num_ratio(1, 2);
    cfg->law_check = P(p, P_CTL_LAW_CHECK) > num_ratio(1, 2);
    cfg->defl_limit = num_sub(num_min(cfg->fault_defl, P(p, P_MODEL_SPRING_TRAVEL)), P(p, P_CTL_DEFL_MARGIN));
    cfg->current_plan = num_mul(P(p, P_CTL_CURRENT_HEADROOM), cfg->current_limit);
    cfg->travel_min = P(p, P_CTL_TRAVEL_MIN);
    cfg->travel_max = P(p, P_CTL_TRAVEL_MAX);
    cfg->press_limit = P(p, P_CTL_PRESS_LIMIT);
}

