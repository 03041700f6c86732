#include "ctl_ctrl.h"

#include <stddef.h>

void ctl_ctrl_init(ctl_ctrl_state_t *st)
{
    *st = (ctl_ctrl_state_t){0};
    st->mode = CTL_MODE_IDLE;
    ctl_traj_hold(&st->traj, num_zero());
    ctl_traj_hold(&st->fin, num_zero());
}

/* one cycle's measurements in SI units */
typedef struct {
    num_t x[2];   /* hand positions from the unwrapped encoders [m] */
    num_t d[2];   /* tip deflections [m] */
    num_t xm;     /* payload position [m] */
    num_t F[2];   /* spring forces on the payload from the deflections [N] */
} ctl_meas_t;

/* sign-extend a 24-bit encoder difference (the counter wraps on purpose) */
static int32_t enc_delta(int32_t now, int32_t last)
{
    uint32_t d = ((uint32_t)now - (uint32_t)last) & 0xFFFFFFu;
    return (d & 0x800000u) ? (int32_t)d - 0x1000000 : (int32_t)d;
}

/* stage 1: input freshness, encoder unwrapping, measurements */
static void sense(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, const ctl_inputs_t *in, ctl_meas_t *m)
{
    const bool complete = in->fresh_drive[0] && in->fresh_drive[1] && in->fresh_sensors;
    if (!complete) {
        st->missing_inputs++;
        /* up to ctl.sensor_timeout cycles are ridden through (predicted); the one after faults */
        if (st->missing_inputs > cfg->sensor_timeout && ctl_mode_props(st->mode)->drives_on) {
            ctl_mode_fault(st, CTL_FAULT_INPUT_TIMEOUT);
        }
    } else {
        st->missing_inputs = 0;
    }
    for (int i = 0; i < 2; ++i) {
        if (in->fresh_drive[i]) {
            if (!st->have_enc) {
                st->pos_counts[i] = enc_delta(in->enc[i], 0);
            } else {
                st->pos_counts[i] += enc_delta(in->enc[i], st->enc_last[i]);
            }
            st->enc_last[i] = in->enc[i];
        }
    }
    if (in->fresh_drive[0] && in->fresh_drive[1]) {
        st->have_enc = true;
    }
    for (int i = 0; i < 2; ++i) {
        m->x[i] = num_mul(num_from_int(st->pos_counts[i]), cfg->m_per_count);
        m->d[i] = in->defl[i];
    }
    m->xm = in->xm;
}

/* stage 2: the observers start over while the drives are off */
static void restart_estimates(ctl_ctrl_state_t *st, const ctl_meas_t *m)
{
    if (!ctl_mode_props(st->mode)->drives_on || st->cycle == 1 || st->restart) {
        ctl_obs_reset(&st->obs_m, m->xm);
        ctl_obs_reset(&st->obs_arm[0], m->x[0]);
        ctl_obs_reset(&st->obs_arm[1], m->x[1]);
        st->u_prev[0] = st->u_prev[1] = num_zero();
        if (st->restart && st->mode == CTL_MODE_SAFE_HOLD) {
            /* the hold taken at the fault came from the estimates that went bad: hold where the encoders are */
            st->x_hold[0] = m->x[0];
            st->x_hold[1] = m->x[1];
        }
        st->restart = false;
    }
}

/* stage 3: supervision of the grasp and the drives (on the inputs that came) */
static void supervise(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, const ctl_inputs_t *in,
                      const ctl_meas_t *m)
{
    if (ctl_mode_props(st->mode)->holding && in->fresh_sensors) {
        if (!in->payload_present) {
            ctl_mode_fault(st, CTL_FAULT_PAYLOAD_LOST);
        } else if (num_abs(m->d[0]) > cfg->fault_defl || num_abs(m->d[1]) > cfg->fault_defl) {
            ctl_mode_fault(st, CTL_FAULT_DEFLECTION);
        }
    }
    for (int i = 0; i < 2; ++i) {
        /* (in FAULT and SAFE_HOLD a fault changes nothing: ctl_mode_fault) */
        if (ctl_mode_props(st->mode)->drives_on && in->fresh_drive[i] && (in->drive_timeout[i] || in->drive_fault[i])) {
            ctl_mode_fault(st, CTL_FAULT_DRIVE);
        }
    }
}

static bool touching(const ctl_ctrl_config_t *cfg, int i, num_t d)
{
    return i == 0 ? d > cfg->contact_defl : d < num_neg(cfg->contact_defl);
}

/* A pad can only push (pad 1 along +x, pad 2 along -x): a spring force of
 * the other sign is a pad come away, no pull on the payload. Taken for a pull
 * (the viscous term of an arm backing off, the deflection of a pad no longer
 * touching) it would drag the payload's estimate after the arm, and the arm
 * after the estimate. */
static num_t push_only(int i, num_t F) { return i == 0 ? num_max(F, num_zero()) : num_min(F, num_zero()); }

/* stage 4: spring forces and the three observers; afterwards st->tel holds
 * the estimates at the next sample, when this step's command takes effect.
 * An input that did not come is ridden through: its observer predicts
 * without a measurement, the spring forces stay as last measured. */
static void estimate(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, const ctl_inputs_t *in, ctl_meas_t *m)
{
    const ctl_coop_config_t *cc = &cfg->coop;
    const bool grasped = ctl_mode_props(st->mode)->holding;
    /* measured spring forces on the payload (from the deflection sensors) */
    for (int i = 0; i < 2; ++i) {
        if (in->fresh_sensors) {
            num_t rel_v = num_sub(st->obs_arm[i].v, st->obs_m.v);
            m->F[i] = num_mac2(cc->k[i], m->d[i], cc->c[i], rel_v);
            if (!grasped && !touching(cfg, i, m->d[i])) {
                m->F[i] = num_zero();
            }
            m->F[i] = push_only(i, m->F[i]);
            st->F_last[i] = m->F[i];
        } else {
            m->F[i] = st->F_last[i];
        }
    }
    /* observers: the payload measured directly and through each arm (x_i - delta_i) */
    const bool all = in->fresh_drive[0] && in->fresh_drive[1] && in->fresh_sensors;
    {
        num_t y_m = all || in->fresh_sensors ? m->xm : st->obs_m.x;
        num_t a_m = num_zero();
        if (grasped) {
            if (all) {
                num_t via1 = num_sub(m->x[0], m->d[0]), via2 = num_sub(m->x[1], m->d[1]);
                /* weights ~ inverse variances: encoder+deflection ~4.6 um^2 each, position 27 um^2 */
                y_m = num_add(num_mul(num_ratio(1, 10), m->xm), num_mul(num_ratio(9, 20), num_add(via1, via2)));
            }
            a_m = num_mul(num_add(m->F[0], m->F[1]), cc->inv_M);
        }
        ctl_obs_step(&cfg->obs_m, &st->obs_m, y_m, a_m);
        for (int i = 0; i < 2; ++i) {
            num_t fr = num_add(num_mul(cc->b[i], st->obs_arm[i].v),
                               ctl_coulomb(cc->fc[i], st->obs_arm[i].v, cc->inv_vel_eps));
            num_t acc = num_mul(num_sub(num_sub(st->u_prev[i], m->F[i]), fr), cc->inv_W[i]);
            ctl_obs_step(&cfg->obs_arm, &st->obs_arm[i], in->fresh_drive[i] ? m->x[i] : st->obs_arm[i].x, acc);
        }
    }
    ctl_ctrl_tel_t *tel = &st->tel;
    tel->xm = st->obs_m.x;
    tel->vm = st->obs_m.v;
    tel->wm = st->obs_m.w;
    num_t Fp[2];
    for (int i = 0; i < 2; ++i) {
        tel->x[i] = st->obs_arm[i].x;
        tel->v[i] = st->obs_arm[i].v;
        Fp[i] = grasped ? push_only(i, num_mac2(cc->k[i], num_sub(tel->x[i], tel->xm), cc->c[i],
                                                 num_sub(tel->v[i], tel->vm)))
                        : num_zero();
    }
    tel->am = grasped ? num_add(num_mul(num_add(Fp[0], Fp[1]), cc->inv_M), tel->wm) : num_zero();
}

/* APPROACH: each pad closes at the approach speed under an arm-local PD with
 * the designed arm poles until its spring deflects; with both in contact the
 * target holds the payload where it is and the squeeze ramps to ctl.f_in */
static void approach(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, const ctl_meas_t *m, num_t u[2])
{
    const ctl_coop_config_t *cc = &cfg->coop;
    const ctl_ctrl_tel_t *tel = &st->tel;
    for (int i = 0; i < 2; ++i) {
        num_t dir = i == 0 ? num_one() : num_neg(num_one());
        /* contact: its spring deflected by contact_defl, or (a pad on a much
         * stiffer spring than the other may push the payload into the softer
         * one without deflecting its own that far) the other pad, touching
         * and standing, feeling twice its contact force. Either for
         * CTL_CONTACT_SAMPLES in a row: a pad that strikes and bounces off
         * does not count. */
        const int j = 1 - i;
        const bool evidence = touching(cfg, i, m->d[i]) ||
                              (st->contact[j] && num_abs(m->F[j]) > num_mul3(num_from_int(2), cc->k[j], cfg->contact_defl));
        st->contact_n[i] = evidence ? st->contact_n[i] + 1 : 0;
        if (st->contact_n[i] >= CTL_CONTACT_SAMPLES) {
            st->contact[i] = true;
        }
        num_t vref = num_zero();
        if (!st->contact[i]) {
            st->approach_v[i] = num_min(num_add(st->approach_v[i], num_mul(cfg->approach_accel[i], cfg->period)),
                                        cfg->approach_speed);
            vref = num_mul(dir, st->approach_v[i]);
            st->approach_ref[i] = num_add(st->approach_ref[i], num_mul(vref, cfg->period));
        }
        num_t e = num_sub(st->approach_ref[i], tel->x[i]);
        num_t de = num_sub(vref, tel->v[i]);
        u[i] = num_mul(cc->W[i], num_mac2(cc->kpd[i], e, cc->kvd[i], de));
        if (cc->friction_comp) {
            u[i] = num_add(u[i], ctl_coulomb(cc->fc[i], vref, cc->inv_vel_eps));
        }
        u[i] = num_sub(u[i], m->F[i]);
    }
    if (st->contact[0] && st->contact[1]) {
        st->ad_prev[0] = st->ad_prev[1] = num_zero();
        ctl_traj_hold(&st->traj, tel->xm);
        st->t_traj = num_zero();
        st->n_traj = 0;
        /* present internal force: F_in = (1 - a) F_1 - a F_2 */
        num_t a = cc->alpha_ff;
        num_t f0 = num_sub(num_mul(num_sub(num_one(), a), m->F[0]), num_mul(a, m->F[1]));
        ctl_mode_ramp_squeeze(cfg, st, f0, cfg->f_in);
        ctl_mode_enter(st, CTL_MODE_GRASP);
    }
}

/* GRASP, HOLD, MOVE, INSERT, RELEASE: the cooperative law on the estimates,
 * then the mode's end condition */
static void cooperate(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, num_t u[2])
{
    ctl_ctrl_tel_t *tel = &st->tel;
    ctl_coop_in_t ci;
    /* sampled 1 us late: a piece boundary that falls on a sample instant
     * (the snap steps there, by design) is then taken the same way by both
     * numeric builds, whose clocks differ by rounding well below that */
    const num_t late = num_add(cfg->period, num_ratio(1, 1000000));
    if (st->mode == CTL_MODE_GRASP) {
        /* while the squeeze builds, the stand carries the payload: the target
         * follows it (the feedback only damps it), so that a payload the
         * approach nudged is not pushed back against the stand's friction on
         * the springs, which the squeeze's deflections have no room for */
        ctl_traj_hold(&st->traj, tel->xm);
    }
    ctl_traj_eval(&st->traj, num_add(st->t_traj, late), &ci.target);
    ctl_traj_eval(&st->fin, num_add(st->t_fin, late), &ci.f_in);
    ci.xm = tel->xm;
    ci.vm = tel->vm;
    ci.am = tel->am;
    ci.fb_limit = st->mode == CTL_MODE_INSERT ? cfg->press_limit : num_zero();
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
    ctl_law_step(&cfg->coop, &ci, &tel->law);
    st->ad_prev[0] = tel->law.ad[0];
    st->ad_prev[1] = tel->law.ad[1];
    tel->target = ci.target;
    tel->f_in = ci.f_in;
    u[0] = tel->law.u[0];
    u[1] = tel->law.u[1];
    /* a plan ends at the sample nearest its end: its clock (n periods) falls
     * on the end only as the numeric build rounds the period, and both
     * builds must change mode in the same cycle */
    const num_t half = num_mul(cfg->period, num_ratio(1, 2));
    if (st->mode == CTL_MODE_GRASP && !(num_add(st->t_fin, half) < st->fin.t_end)) {
        ctl_mode_enter(st, CTL_MODE_HOLD);
    } else if (st->mode == CTL_MODE_MOVE && !(num_add(st->t_traj, half) < st->traj.t_end)) {
        ctl_mode_enter(st, CTL_MODE_HOLD);
    } else if (st->mode == CTL_MODE_RELEASE && !(num_add(st->t_fin, half) < st->fin.t_end)) {
        ctl_mode_enter(st, CTL_MODE_IDLE);
    }
}

/* SAFE_HOLD: each axis holds where it was when the fault came, under the
 * arm-local PD with the designed arm poles, against the spring force it
 * measures (or last measured): the payload stays squeezed where it is. On
 * RELEASE each axis backs off at the approach speed to the goal
 * ctl_ctrl_request_mode set (its spring's deflection and a contact distance
 * more), then the controller is IDLE. */
static void safe_hold(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, const ctl_meas_t *m, num_t u[2])
{
    const ctl_coop_config_t *cc = &cfg->coop;
    const ctl_ctrl_tel_t *tel = &st->tel;
    bool backed_off = true;
    for (int i = 0; i < 2; ++i) {
        num_t vref = num_zero();
        if (st->releasing) {
            const num_t out = i == 0 ? num_neg(num_one()) : num_one();
            const num_t left = num_mul(out, num_sub(st->approach_ref[i], st->x_hold[i]));
            if (left > num_zero()) {
                vref = num_mul(out, cfg->approach_speed);
                st->x_hold[i] = num_add(st->x_hold[i], num_mul(out, num_min(left, num_mul(cfg->approach_speed, cfg->period))));
                backed_off = false;
            }
        }
        const num_t e = num_sub(st->x_hold[i], tel->x[i]);
        u[i] = num_add(num_mul(cc->W[i], num_mac2(cc->kpd[i], e, cc->kvd[i], num_sub(vref, tel->v[i]))), m->F[i]);
    }
    if (st->releasing && backed_off) {
        st->releasing = false;
        st->fault = CTL_FAULT_NONE;
        ctl_mode_enter(st, CTL_MODE_IDLE);
    }
}

/* stage 5: the mode's command (force on each carriage [N]); false when the
 * drives are to be off */
static bool act(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, const ctl_meas_t *m, num_t u[2])
{
    u[0] = u[1] = num_zero();
    st->t_mode = num_add(st->t_mode, cfg->period);
    const ctl_mode_props_t *mp = ctl_mode_props(st->mode);
    if (!mp->drives_on) {
        return false;
    }
    if (st->mode == CTL_MODE_SAFE_HOLD) {
        safe_hold(cfg, st, m, u);
        return st->mode == CTL_MODE_SAFE_HOLD;
    }
    if (mp->holding) {
        cooperate(cfg, st, u);
    } else {
        approach(cfg, st, m, u);
    }
    return true;
}

/* stage 6: the trajectory clocks count cycles (a time summed period by period
 * drifts by rounding: in float by tens of microseconds over a second) */
static void advance_clocks(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st)
{
    st->n_traj++;
    st->n_fin++;
    st->t_traj = num_mul(num_from_int((int32_t)st->n_traj), cfg->period);
    st->t_fin = num_mul(num_from_int((int32_t)st->n_fin), cfg->period);
}

/* stage 7: disturbance compensation and the servo (force -> current, clamped
 * to the limit); what is applied feeds the observers, so saturation winds
 * nothing up */
static void servo(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, bool enable, num_t u[2], ctl_outputs_t *out)
{
    const ctl_coop_config_t *cc = &cfg->coop;
    /* disturbance-observer compensation: the arm observers' unknown
     * acceleration w_i is what the model of eq. 3-29 misses (static friction
     * above all); cancelling W_i w_i restores the designed arm dynamics. */
    if (cfg->dob && enable) {
        for (int i = 0; i < 2; ++i) {
            u[i] = num_sub(u[i], num_mul(cc->W[i], st->obs_arm[i].w));
        }
    }
    for (int i = 0; i < 2; ++i) {
        num_t amps = num_mul(u[i], cfg->inv_force_per_amp);
        num_t lim = cfg->current_limit;
#if !CTL_FIXED
        if (!(amps - amps == (num_t)0)) {
            /* NaN or infinite (float only; the fixed build saturates): clamped, a NaN would become a rail
             * (full reverse). No current this cycle, and a fault: SAFE_HOLD while holding, on estimates
             * started over from the next measurement */
            amps = num_zero();
            ctl_mode_fault(st, CTL_FAULT_NUMERIC);
            st->restart = true;
        }
#endif
        out->saturated[i] = amps > lim || amps < num_neg(lim);
        amps = enable ? num_clamp(amps, num_neg(lim), lim) : num_zero();
        out->current[i] = amps;
        out->enable[i] = enable;
        st->u_prev[i] = num_mul(amps, cfg->force_per_amp);
        st->tel.u_applied[i] = st->u_prev[i];
    }
}

void ctl_ctrl_step(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, const ctl_inputs_t *in, ctl_outputs_t *out)
{
    ctl_meas_t m;
    num_t u[2];
    st->cycle++;
    sense(cfg, st, in, &m);
    restart_estimates(st, &m);
    supervise(cfg, st, in, &m);
    estimate(cfg, st, in, &m);
    bool enable = act(cfg, st, &m, u);
    advance_clocks(cfg, st);
    servo(cfg, st, enable, u, out);
}
