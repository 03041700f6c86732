#include "ctl_ctrl.h"

#include <stddef.h>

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
    /* allocation (3.4): a number alpha, or -1 for stiffness-proportional shares
     * (each spring then deflects by the same amount for the net force) */
    num_t a = P(p, P_CTL_ALLOC);
    if (a < num_zero()) {
        a = num_div(c->k[0], num_add(c->k[0], c->k[1]));
    }
    c->alpha_ff = a;
    num_t afb = P(p, P_CTL_ALLOC_FB);
    c->alpha_fb = afb < num_ratio(-3, 2) ? a : afb;
    ctl_coop_derive(c);

    ctl_obs_configure(&cfg->obs_m, P(p, P_CTL_OBS_POLE), period);
    ctl_obs_configure(&cfg->obs_arm, P(p, P_CTL_ARM_OBS_POLE), period);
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
    cfg->mu = P(p, P_MODEL_MU);
    cfg->gravity = P(p, P_MODEL_GRAVITY);
    cfg->move_duration = P(p, P_CTL_MOVE_DURATION);
    cfg->move_transition = P(p, P_CTL_MOVE_TRANSITION);
    cfg->sensor_timeout = (uint32_t)num_to_int(P(p, P_CTL_SENSOR_TIMEOUT));
    cfg->dob = P(p, P_CTL_DOB) > num_ratio(1, 2);
}

void ctl_ctrl_init(ctl_ctrl_state_t *st)
{
    *st = (ctl_ctrl_state_t){0};
    st->mode = CTL_MODE_IDLE;
    ctl_traj_hold(&st->traj, num_zero());
    ctl_traj_hold(&st->fin, num_zero());
}

static void enter(ctl_ctrl_state_t *st, ctl_mode_t m)
{
    st->mode = m;
    st->t_mode = num_zero();
}

static void fault(ctl_ctrl_state_t *st, ctl_fault_t f)
{
    if (st->mode != CTL_MODE_FAULT) {
        st->fault = f;
        enter(st, CTL_MODE_FAULT);
    }
}

static bool holding(ctl_mode_t m)
{
    return m == CTL_MODE_GRASP || m == CTL_MODE_HOLD || m == CTL_MODE_MOVE || m == CTL_MODE_INSERT ||
           m == CTL_MODE_RELEASE;
}

/* start a jerk-continuous ramp of the internal force from its present value */
static void ramp_fin(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, num_t from, num_t to)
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
        enter(st, CTL_MODE_APPROACH);
        st->contact[0] = st->contact[1] = false;
        st->approach_ref[0] = st->obs_arm[0].x;
        st->approach_ref[1] = st->obs_arm[1].x;
        return true;
    case CTL_MODE_RELEASE:
        if (!(st->mode == CTL_MODE_HOLD || st->mode == CTL_MODE_INSERT || st->mode == CTL_MODE_GRASP)) {
            return false;
        }
        ramp_fin(cfg, st, fin_now(st), num_zero());
        enter(st, CTL_MODE_RELEASE);
        return true;
    case CTL_MODE_IDLE:
        st->fault = CTL_FAULT_NONE;
        enter(st, CTL_MODE_IDLE);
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
        enter(st, insert ? CTL_MODE_INSERT : CTL_MODE_MOVE);
    }
    return true;
}

void ctl_ctrl_param_changed(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, uint32_t index)
{
    if (index == P_CTL_F_IN && (st->mode == CTL_MODE_HOLD || st->mode == CTL_MODE_MOVE ||
                                st->mode == CTL_MODE_INSERT || st->mode == CTL_MODE_GRASP)) {
        ramp_fin(cfg, st, fin_now(st), cfg->f_in);
    }
}

/* sign-extend a 24-bit encoder difference (the counter wraps on purpose) */
static int32_t enc_delta(int32_t now, int32_t last)
{
    uint32_t d = ((uint32_t)now - (uint32_t)last) & 0xFFFFFFu;
    return (d & 0x800000u) ? (int32_t)d - 0x1000000 : (int32_t)d;
}

void ctl_ctrl_step(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, const ctl_inputs_t *in, ctl_outputs_t *out)
{
    const ctl_coop_config_t *cc = &cfg->coop;
    st->cycle++;
    if (!in->complete) {
        st->missing_inputs++;
        if (st->missing_inputs >= cfg->sensor_timeout && st->mode != CTL_MODE_IDLE) {
            fault(st, CTL_FAULT_INPUT_TIMEOUT);
        }
    } else {
        st->missing_inputs = 0;
    }

    if (in->complete) {
        for (int i = 0; i < 2; ++i) {
            if (!st->have_enc) {
                st->pos_counts[i] = enc_delta(in->enc[i], 0);
            } else {
                st->pos_counts[i] += enc_delta(in->enc[i], st->enc_last[i]);
            }
            st->enc_last[i] = in->enc[i];
        }
        st->have_enc = true;
    }

    num_t x[2], d[2];
    for (int i = 0; i < 2; ++i) {
        x[i] = num_mul(num_from_int(st->pos_counts[i]), cfg->m_per_count);
        d[i] = num_from_decimal(in->defl_um[i], -6);
    }
    num_t xm_s = num_from_decimal(in->xm_um, -6);

    if (st->mode == CTL_MODE_IDLE || st->mode == CTL_MODE_FAULT || st->cycle == 1) {
        ctl_obs_reset(&st->obs_m, xm_s);
        ctl_obs_reset(&st->obs_arm[0], x[0]);
        ctl_obs_reset(&st->obs_arm[1], x[1]);
        st->u_prev[0] = st->u_prev[1] = num_zero();
    }

    /* supervision of the grasp */
    if (holding(st->mode) && in->complete) {
        if (!(in->sens_status & CTL_SENS_PAYLOAD_PRESENT)) {
            fault(st, CTL_FAULT_PAYLOAD_LOST);
        } else if (num_abs(d[0]) > cfg->fault_defl || num_abs(d[1]) > cfg->fault_defl) {
            fault(st, CTL_FAULT_DEFLECTION);
        }
    }
    if (st->mode != CTL_MODE_IDLE && st->mode != CTL_MODE_FAULT && in->complete &&
        ((in->drive_status[0] | in->drive_status[1]) & (CTL_DRIVE_TIMEOUT | CTL_DRIVE_FAULT))) {
        fault(st, CTL_FAULT_DRIVE);
    }

    bool grasped = holding(st->mode);
    /* measured spring forces on the payload (from the deflection sensors) */
    num_t F[2];
    for (int i = 0; i < 2; ++i) {
        num_t rel_v = num_sub(st->obs_arm[i].v, st->obs_m.v);
        F[i] = num_mac2(cc->k[i], d[i], cc->c[i], rel_v);
        if (!grasped && !(i == 0 ? d[i] > cfg->contact_defl : d[i] < num_neg(cfg->contact_defl))) {
            F[i] = num_zero();
        }
    }

    /* observers: the payload measured directly and through each arm (x_i - delta_i) */
    if (in->complete) {
        num_t y_m = xm_s;
        num_t a_m = num_zero();
        if (grasped) {
            num_t via1 = num_sub(x[0], d[0]), via2 = num_sub(x[1], d[1]);
            /* weights ~ inverse variances: encoder+deflection ~4.6 um^2 each, position 27 um^2 */
            y_m = num_add(num_mul(num_ratio(1, 10), xm_s),
                          num_mul(num_ratio(9, 20), num_add(via1, via2)));
            a_m = num_mul(num_add(F[0], F[1]), cc->inv_M);
        }
        ctl_obs_step(&cfg->obs_m, &st->obs_m, y_m, a_m);
        for (int i = 0; i < 2; ++i) {
            num_t fr = num_add(num_mul(cc->b[i], st->obs_arm[i].v), ctl_coulomb(cc->fc[i], st->obs_arm[i].v, cc->inv_vel_eps));
            num_t acc = num_mul(num_sub(num_sub(st->u_prev[i], F[i]), fr), cc->inv_W[i]);
            ctl_obs_step(&cfg->obs_arm, &st->obs_arm[i], x[i], acc);
        }
    }

    /* estimates at the next sample, when this step's command takes effect */
    ctl_ctrl_tel_t *tel = &st->tel;
    tel->xm = st->obs_m.x;
    tel->vm = st->obs_m.v;
    tel->wm = st->obs_m.w;
    num_t Fp[2];
    for (int i = 0; i < 2; ++i) {
        tel->x[i] = st->obs_arm[i].x;
        tel->v[i] = st->obs_arm[i].v;
        Fp[i] = grasped ? num_mac2(cc->k[i], num_sub(tel->x[i], tel->xm), cc->c[i], num_sub(tel->v[i], tel->vm))
                        : num_zero();
    }
    tel->am = grasped ? num_add(num_mul(num_add(Fp[0], Fp[1]), cc->inv_M), tel->wm) : num_zero();

    num_t u[2] = {num_zero(), num_zero()};
    bool enable = false;
    st->t_mode = num_add(st->t_mode, cfg->period);
    switch (st->mode) {
    case CTL_MODE_IDLE:
    case CTL_MODE_FAULT:
        break;
    case CTL_MODE_APPROACH: {
        enable = true;
        for (int i = 0; i < 2; ++i) {
            num_t dir = i == 0 ? num_one() : num_neg(num_one());
            bool touch = i == 0 ? d[0] > cfg->contact_defl : d[1] < num_neg(cfg->contact_defl);
            if (touch) {
                st->contact[i] = true;
            }
            num_t vref = num_zero();
            if (!st->contact[i]) {
                vref = num_mul(dir, cfg->approach_speed);
                st->approach_ref[i] = num_add(st->approach_ref[i], num_mul(vref, cfg->period));
            }
            /* arm-local PD with the designed arm poles */
            num_t e = num_sub(st->approach_ref[i], tel->x[i]);
            num_t de = num_sub(vref, tel->v[i]);
            u[i] = num_mul(cc->W[i], num_mac2(cc->kpd[i], e, cc->kvd[i], de));
            if (cc->friction_comp) {
                u[i] = num_add(u[i], ctl_coulomb(cc->fc[i], vref, cc->inv_vel_eps));
            }
            u[i] = num_sub(u[i], F[i]);
        }
        if (st->contact[0] && st->contact[1]) {
            st->ad_prev[0] = st->ad_prev[1] = num_zero();
            ctl_traj_hold(&st->traj, tel->xm);
            st->t_traj = num_zero();
            st->n_traj = 0;
            /* present internal force: F_in = (1 - a) F_1 - a F_2 */
            num_t a = cc->alpha_ff;
            num_t f0 = num_sub(num_mul(num_sub(num_one(), a), F[0]), num_mul(a, F[1]));
            ramp_fin(cfg, st, f0, cfg->f_in);
            enter(st, CTL_MODE_GRASP);
        }
        break;
    }
    case CTL_MODE_GRASP:
    case CTL_MODE_HOLD:
    case CTL_MODE_MOVE:
    case CTL_MODE_INSERT:
    case CTL_MODE_RELEASE: {
        enable = true;
        ctl_coop_in_t ci;
        /* sampled 1 us late: a piece boundary that falls on a sample instant
         * (the snap steps there, by design) is then taken the same way by both
         * numeric builds, whose clocks differ by rounding well below that */
        const num_t late = num_add(cfg->period, num_ratio(1, 1000000));
        ctl_traj_eval(&st->traj, num_add(st->t_traj, late), &ci.target);
        ctl_traj_eval(&st->fin, num_add(st->t_fin, late), &ci.f_in);
        ci.xm = tel->xm;
        ci.vm = tel->vm;
        ci.am = tel->am;
        for (int i = 0; i < 2; ++i) {
            ci.x[i] = tel->x[i];
            ci.v[i] = tel->v[i];
            /* the arm's acceleration enters only through the viscous terms
             * (Lambda_i / K_i); the arm tracks its target, so the last target
             * acceleration stands for it. The model estimate (u - F)/W would
             * feed this step's command back into itself and, through
             * K_vi Lambda_i / (K_i W_i) ~ 0.5, ring at the Nyquist rate. */
            ci.a[i] = st->ad_prev[i];
        }
        ctl_coop_step(cc, &ci, &tel->law);
        st->ad_prev[0] = tel->law.ad[0];
        st->ad_prev[1] = tel->law.ad[1];
        tel->target = ci.target;
        tel->f_in = ci.f_in;
        u[0] = tel->law.u[0];
        u[1] = tel->law.u[1];
        if (st->mode == CTL_MODE_GRASP && !(st->t_fin < st->fin.t_end)) {
            enter(st, CTL_MODE_HOLD);
        } else if (st->mode == CTL_MODE_MOVE && !(st->t_traj < st->traj.t_end)) {
            enter(st, CTL_MODE_HOLD);
        } else if (st->mode == CTL_MODE_RELEASE && !(st->t_fin < st->fin.t_end)) {
            enter(st, CTL_MODE_IDLE);
        }
        break;
    }
    }
    /* the clocks count cycles: a time summed period by period drifts by
     * rounding (in float by tens of microseconds over a second) */
    st->n_traj++;
    st->n_fin++;
    st->t_traj = num_mul(num_from_int((int32_t)st->n_traj), cfg->period);
    st->t_fin = num_mul(num_from_int((int32_t)st->n_fin), cfg->period);

    /* disturbance-observer compensation: the arm observers' unknown
     * acceleration w_i is what the model of eq. 3-29 misses (static friction
     * above all); cancelling W_i w_i restores the designed arm dynamics. */
    if (cfg->dob && enable) {
        for (int i = 0; i < 2; ++i) {
            u[i] = num_sub(u[i], num_mul(cc->W[i], st->obs_arm[i].w));
        }
    }

    /* servo: force -> current, clamped to the limit; what is applied feeds the
     * observers, so saturation winds nothing up */
    for (int i = 0; i < 2; ++i) {
        num_t amps = num_mul(u[i], cfg->inv_force_per_amp);
        num_t lim = cfg->current_limit;
        out->saturated[i] = amps > lim || amps < num_neg(lim);
        amps = enable ? num_clamp(amps, num_neg(lim), lim) : num_zero();
        out->current_ma[i] = num_to_int(num_mul(amps, num_from_int(1000)));
        out->enable[i] = enable;
        st->u_prev[i] = num_mul(amps, cfg->force_per_amp);
        tel->u_applied[i] = st->u_prev[i];
    }
}
