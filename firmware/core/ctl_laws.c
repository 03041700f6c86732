/* ctl_laws.c - the cooperative laws the thesis compares with its own (3.2.2,
 * Table 3.1, and the rigid-arm law of 3.5), written for the testbed's two
 * spring-tipped axes so that one firmware can run each of them under the same
 * supervisor, observers, pre-flight and fault reactions (docs/laws.md).
 *
 * Every law gets the same servo: an arm's position loop has the designed arm
 * poles with its spring counted in (K_pi = W_i K_pid - k_i, K_vi = W_i K_vid,
 * as eq. 3-41 sets them), and where a law closes a loop on the payload it has
 * the designed payload poles. No gain is tuned on a scenario.
 *
 * Signs as everywhere in the core: arm 1 pushes the payload along +x
 * (F_1 > 0), arm 2 along -x; x_i is the hand with x_i = x_m at zero
 * deflection. */
#include "ctl_coop.h"

/* friction model as the elastic law compensates it (rail viscous and Coulomb) */
static num_t rail_friction(const ctl_coop_config_t *cfg, int i, num_t v)
{
    if (!cfg->friction_comp) {
        return num_zero();
    }
    return num_add(num_mul(cfg->b[i], v), ctl_coulomb(cfg->fc[i], v, cfg->inv_vel_eps));
}

static num_t sgn_of(int i) { return i == 0 ? num_one() : num_neg(num_one()); }

/* an arm's PD toward (xd, vd): K_pi e + K_vi e', errors kept for telemetry */
static num_t arm_pd(const ctl_coop_config_t *cfg, const ctl_coop_in_t *in, int i, num_t xd, num_t vd, num_t ad,
                    ctl_coop_out_t *out)
{
    out->xd[i] = xd;
    out->vd[i] = vd;
    out->ad[i] = ad;
    out->e[i] = num_sub(xd, in->x[i]);
    out->de[i] = num_sub(vd, in->v[i]);
    return num_mac2(cfg->kp[i], out->e[i], cfg->kv[i], out->de[i]);
}

/* payload errors, and the net force's feedback part with the press cap of INSERT */
static num_t payload_feedback(const ctl_coop_in_t *in, num_t kpm, num_t kvm, ctl_coop_out_t *out)
{
    out->em = num_sub(in->target.x, in->xm);
    out->dem = num_sub(in->target.v, in->vm);
    num_t stiff = num_mul(kpm, out->em);
    if (in->fb_limit > num_zero()) {
        stiff = num_clamp(stiff, num_neg(in->fb_limit), in->fb_limit);
    }
    return num_add(stiff, num_mul(kvm, out->dem));
}

/* 3.5, the rigid-arm law, on elastic tips: each hand is taken to hold the
 * payload rigidly (x_id = x_md), its command is the feedforward of its own
 * motion plus its share of the net force, applied as if it reached the
 * payload at once (eq. 3-14 on a linear axis: J = 1, H = W, no Coriolis or
 * gravity along the rail), and the payload loop's gains count the arms'
 * masses with the payload's (eq. 3-24: K_pm = (M + W_1 + W_2) K_pmd). The
 * springs appear nowhere: what 3.6 argues goes wrong with that is what the
 * HIL measures. The payload is the estimate every law uses. */
static void rigid_step(const ctl_coop_config_t *cfg, const ctl_coop_in_t *in, ctl_coop_out_t *out)
{
    const ctl_traj_sample_t *r = &in->target;
    const num_t ff = num_mul(cfg->M, r->a);
    const num_t fb = payload_feedback(in, cfg->kpm_rigid, cfg->kvm_rigid, out); /* eq. 3-15, 3-24 */
    out->fmd = num_add(ff, fb);
    const num_t share_ff[2] = {cfg->alpha_ff, num_sub(num_one(), cfg->alpha_ff)};
    const num_t share_fb[2] = {cfg->alpha_fb, num_sub(num_one(), cfg->alpha_fb)};
    for (int i = 0; i < 2; ++i) {
        out->fd[i] = num_add(num_mac2(share_ff[i], ff, share_fb[i], fb), num_mul(sgn_of(i), in->f_in.x));
        out->xd[i] = r->x;
        out->vd[i] = r->v;
        out->ad[i] = r->a;
        out->e[i] = num_sub(r->x, in->x[i]);
        out->de[i] = num_sub(r->v, in->v[i]);
        /* eq. 3-14: tau_i = H_i J_i^-1 x''_id + ... + J_i^T F_id */
        out->u[i] = num_add(num_add(num_mul(cfg->W[i], r->a), out->fd[i]), rail_friction(cfg, i, in->v[i]));
    }
}

/* (1) of 3.2.2, the virtual-target method [Kurono 1975]: both arms PD
 * position-controlled toward targets set inside the payload, so that each
 * pushes by its servo stiffness times how far its target lies beyond it; the
 * targets move with the payload's target. Nothing compensates the payload's
 * dynamics and no loop is closed on the payload. On elastic tips the offset
 * that squeezes by F_in counts the spring in series with the servo:
 * d_i = F_in (1/k_i + 1/K_pi) (at rest K_pi (d_i - delta_i) = k_i delta_i = F_in). */
static void virtual_target_step(const ctl_coop_config_t *cfg, const ctl_coop_in_t *in, ctl_coop_out_t *out)
{
    const ctl_traj_sample_t *r = &in->target;
    out->em = num_sub(r->x, in->xm);
    out->dem = num_sub(r->v, in->vm);
    out->fmd = num_zero();
    for (int i = 0; i < 2; ++i) {
        const num_t s = sgn_of(i);
        out->fd[i] = num_mul(s, in->f_in.x);
        const num_t xd = num_add(r->x, num_mul3(s, in->f_in.x, cfg->vt_compliance[i]));
        const num_t vd = num_add(r->v, num_mul3(s, in->f_in.v, cfg->vt_compliance[i]));
        const num_t ad = num_add(r->a, num_mul3(s, in->f_in.a, cfg->vt_compliance[i]));
        out->u[i] = num_add(arm_pd(cfg, in, i, xd, vd, ad, out), rail_friction(cfg, i, in->v[i]));
    }
}

/* (2) of 3.2.2, leader/follower [Nakano 1974, Ishida 1977]: arm 1 (the
 * leader) is position-controlled so that the payload reaches its target
 * (its hand target is the payload's plus the deflection that carries the
 * squeeze, x_1d = x_md + F_in / k_1); arm 2 (the follower) is
 * force-controlled to the internal force by correcting its position from
 * the measured payload (x_2d = x_m + F_2d / k_2, F_2d = -F_in, the force as
 * a feedforward). Neither compensates the payload's dynamics. With
 * kim_offset the leader's PD command also carries the internal force it
 * holds [Kim 1990]; without it a PD leader settles off its target by
 * F_in / K_p1, which is the offset Kim pointed out. */
static void leader_follower_step(const ctl_coop_config_t *cfg, const ctl_coop_in_t *in, bool kim_offset,
                                 ctl_coop_out_t *out)
{
    const ctl_traj_sample_t *r = &in->target;
    out->em = num_sub(r->x, in->xm);
    out->dem = num_sub(r->v, in->vm);
    out->fmd = num_zero();
    /* the leader */
    out->fd[0] = in->f_in.x;
    {
        const num_t xd = num_add(r->x, num_mul(in->f_in.x, cfg->inv_k[0]));
        const num_t vd = num_add(r->v, num_mul(in->f_in.v, cfg->inv_k[0]));
        const num_t ad = num_add(r->a, num_mul(in->f_in.a, cfg->inv_k[0]));
        num_t u = num_add(arm_pd(cfg, in, 0, xd, vd, ad, out), rail_friction(cfg, 0, in->v[0]));
        out->u[0] = kim_offset ? num_add(u, in->f_in.x) : u;
    }
    /* the follower */
    {
        const num_t F2d = num_neg(in->f_in.x);
        out->fd[1] = F2d;
        const num_t xd = num_add(in->xm, num_mul(F2d, cfg->inv_k[1]));
        const num_t vd = num_sub(in->vm, num_mul(in->f_in.v, cfg->inv_k[1]));
        const num_t ad = num_sub(in->am, num_mul(in->f_in.a, cfg->inv_k[1]));
        out->u[1] = num_add(num_add(arm_pd(cfg, in, 1, xd, vd, ad, out), F2d), rail_friction(cfg, 1, in->v[1]));
    }
}

void ctl_law_step(const ctl_coop_config_t *cfg, const ctl_coop_in_t *in, ctl_coop_out_t *out)
{
    switch (cfg->law) {
    case CTL_LAW_RIGID:
        rigid_step(cfg, in, out);
        return;
    case CTL_LAW_VIRTUAL_TARGET:
        virtual_target_step(cfg, in, out);
        return;
    case CTL_LAW_LEADER_FOLLOWER:
        leader_follower_step(cfg, in, false, out);
        return;
    case CTL_LAW_LEADER_FOLLOWER_KIM:
        leader_follower_step(cfg, in, true, out);
        return;
    case CTL_LAW_ELASTIC:
    case CTL_LAW_LEADER_FOLLOWER_TRAJ: /* the elastic law with all of the net force on arm 1 (configured so) */
    default:
        ctl_coop_step(cfg, in, out);
        return;
    }
}

void ctl_law_check_picture(ctl_law_t law, num_t alpha_ff, num_t alpha_fb, num_t k1, num_t k2, num_t *share,
                           num_t *share_fb, num_t *gain)
{
    *share = alpha_ff;
    *share_fb = alpha_fb;
    *gain = num_one();
    if (law == CTL_LAW_LEADER_FOLLOWER_TRAJ) {
        *share = *share_fb = num_one();  /* the allocation at its extreme (ctl_law_derive) */
    } else if (law == CTL_LAW_VIRTUAL_TARGET) {
        *share = *share_fb = num_div(k1, num_add(k1, k2));
        *gain = num_from_int(2);
    } else if (law == CTL_LAW_LEADER_FOLLOWER || law == CTL_LAW_LEADER_FOLLOWER_KIM) {
        *share = *share_fb = num_one();
        *gain = num_from_int(2);
    } else if (law == CTL_LAW_RIGID) {
        *gain = num_from_int(2);
    }
}

void ctl_law_derive(ctl_coop_config_t *cfg)
{
    if (cfg->law == CTL_LAW_LEADER_FOLLOWER_TRAJ) {
        /* 3.4.2, example 2: the follower also receives the target trajectory
         * and compensates its own dynamics; the leader takes all of the net
         * force (its feedforward and its feedback), the follower only the
         * internal force: the allocation at its extreme */
        cfg->alpha_ff = cfg->alpha_fb = num_one();
    }
    ctl_coop_derive(cfg);
    /* eq. 3-24: the rigid law's payload gains count every mass that moves with it */
    const num_t W_all = num_add(cfg->M, num_add(cfg->W[0], cfg->W[1]));
    cfg->kpm_rigid = num_mul(W_all, cfg->kpmd);
    cfg->kvm_rigid = num_mul(W_all, cfg->kvmd);
    /* the pre-flight's picture of each law: the elastic law (and 3.4.2's
     * follower) carry the payload's inertial force as they allocate it, with
     * the payload's designed poles; the virtual target and the leader/follower
     * carry it through springs that nothing damps but themselves (the virtual
     * target by both springs in proportion to their stiffness, the leader
     * alone), and a lightly damped spring driven by a rising force may
     * overshoot it up to twice; the rigid law is refused before that matters */
    ctl_law_check_picture(cfg->law, cfg->alpha_ff, cfg->alpha_fb, cfg->k[0], cfg->k[1], &cfg->check_share,
                          &cfg->check_share_fb, &cfg->check_gain);
    for (int i = 0; i < 2; ++i) {
        /* the spring in series with the servo stiffness (virtual target); a
         * servo no stiffer than its spring is refused by the gains' pre-flight */
        const num_t ks = num_max(cfg->kp[i], num_ratio(1, 1000));
        cfg->vt_compliance[i] = num_add(cfg->inv_k[i], num_div(num_one(), ks));
    }
}
