#include "ctl_coop.h"

void ctl_alloc_shares(num_t alloc, num_t alloc_fb, num_t k1, num_t k2, num_t *alpha_ff, num_t *alpha_fb)
{
    /* allocation (3.4): a number alpha, or -1 for stiffness-proportional shares
     * (each spring then deflects by the same amount for the net force) */
    num_t a = alloc;
    if (a < num_zero()) {
        a = num_div(k1, num_add(k1, k2));
    }
    *alpha_ff = a;
    /* eq. 3-12/3-13: the feedback part may be split otherwise; -2 = the same */
    *alpha_fb = alloc_fb < num_ratio(-3, 2) ? a : alloc_fb;
}

void ctl_coop_derive(ctl_coop_config_t *cfg)
{
    /* eq. 3-41: K_pm = M K_pmd, K_vm = M K_vmd, K_pi = W_i K_pid - K_i, K_vi = W_i K_vid.
     * In one dimension A_i = 1, so the erratum (A^-1 K A printed, A K A^-1
     * needed) does not arise here; the n-arm library carries it. */
    cfg->kpm = num_mul(cfg->M, cfg->kpmd);
    cfg->kvm = num_mul(cfg->M, cfg->kvmd);
    for (int i = 0; i < 2; ++i) {
        cfg->kp[i] = num_sub(num_mul(cfg->W[i], cfg->kpd[i]), cfg->k[i]);
        cfg->kv[i] = num_mul(cfg->W[i], cfg->kvd[i]);
        cfg->inv_k[i] = num_div(num_one(), cfg->k[i]);
        cfg->inv_W[i] = num_div(num_one(), cfg->W[i]);
        /* constants of the hand-target derivatives (see ctl_coop_step) */
        num_t ck = num_mul(cfg->c[i], cfg->inv_k[i]);
        num_t ck2 = num_mul(ck, ck);
        num_t kv2_kp = num_sub(num_mul(cfg->kvd[i], cfg->kvd[i]), cfg->kpd[i]);
        cfg->ck[i] = ck;
        cfg->g[i] = num_add(num_mul(ck, cfg->kvd[i]), num_mul(ck2, kv2_kp));
        cfg->inv_1pg[i] = num_div(num_one(), num_add(num_one(), cfg->g[i]));
        cfg->e_gain[i] = num_add(num_mul(ck, cfg->kpd[i]), num_mul3(ck2, cfg->kvd[i], cfg->kpd[i]));
        cfg->e3_de[i] = kv2_kp;
        cfg->e3_e[i] = num_mul(cfg->kvd[i], cfg->kpd[i]);
    }
    cfg->inv_M = num_div(num_one(), cfg->M);
    cfg->inv_vel_eps = num_div(num_one(), cfg->vel_eps);
}

num_t ctl_coulomb(num_t fc, num_t v, num_t inv_vel_eps)
{
    num_t s = num_clamp(num_mul(v, inv_vel_eps), num_neg(num_one()), num_one());
    return num_mul(fc, s);
}

void ctl_coop_step(const ctl_coop_config_t *cfg, const ctl_coop_in_t *in, ctl_coop_out_t *out)
{
    const ctl_traj_sample_t *r = &in->target;
    /* payload errors e = x_md - x_m and derivatives */
    num_t e = num_sub(r->x, in->xm);
    num_t de = num_sub(r->v, in->vm);
    /* payload jerk from the springs' force rate (external force taken as constant):
     * M x'''_m = sum_i k_i (v_i - v_m) + c_i (a_i - a_m) */
    num_t dF_sum = num_zero();
    for (int i = 0; i < 2; ++i) {
        dF_sum = num_add(dF_sum, num_mac2(cfg->k[i], num_sub(in->v[i], in->vm), cfg->c[i], num_sub(in->a[i], in->am)));
    }
    num_t jm = num_mul(dF_sum, cfg->inv_M);
    num_t am = in->am;
    if (in->fb_limit > num_zero()) {
        /* pressing: something outside the model (a wall) may hold the payload,
         * so its spring forces no longer tell its acceleration and jerk; it
         * is taken to follow the (slow) press plan */
        am = r->a;
        jm = r->j;
    }
    num_t dde = num_sub(r->a, am);
    num_t ddde = num_sub(r->j, jm);

    /* eq. 3-30 split into feedforward and feedback parts (Phi = 0 on a horizontal rail):
     * F_md = M x''_md + K_pm e + K_vm e' ; and its first two time derivatives */
    num_t ff0 = num_mul(cfg->M, r->a), ff1 = num_mul(cfg->M, r->j), ff2 = num_mul(cfg->M, r->s);
    num_t fb0 = num_mac2(cfg->kpm, e, cfg->kvm, de);
    num_t fb1 = num_mac2(cfg->kpm, de, cfg->kvm, dde);
    num_t fb2 = num_mac2(cfg->kpm, dde, cfg->kvm, ddde);
    if (in->fb_limit > num_zero()) {
        /* pressing against something: the stiffness term is capped at the
         * push, the damping stays (a capped sum would leave a payload that
         * leaves the wall accelerating back at it undamped). The feedback
         * force's rates are the damping's alone, capped or not: a rate that
         * jumped where the cap sets in would jump the hand targets' rates. */
        fb0 = num_add(num_clamp(num_mul(cfg->kpm, e), num_neg(in->fb_limit), in->fb_limit), num_mul(cfg->kvm, de));
        fb1 = num_mul(cfg->kvm, dde);
        fb2 = num_mul(cfg->kvm, ddde);
    }
    out->fmd = num_add(ff0, fb0);
    out->em = e;
    out->dem = de;

    /* allocation (3.4, eq. 3-12/3-13 per component) plus the internal force:
     * F_1d = a_ff ff + a_fb fb + F_in,  F_2d = (1-a_ff) ff + (1-a_fb) fb - F_in */
    num_t share_ff[2] = {cfg->alpha_ff, num_sub(num_one(), cfg->alpha_ff)};
    num_t share_fb[2] = {cfg->alpha_fb, num_sub(num_one(), cfg->alpha_fb)};
    for (int i = 0; i < 2; ++i) {
        num_t sgn = i == 0 ? num_one() : num_neg(num_one());
        num_t F0 = num_add(num_mac2(share_ff[i], ff0, share_fb[i], fb0), num_mul(sgn, in->f_in.x));
        num_t F1 = num_add(num_mac2(share_ff[i], ff1, share_fb[i], fb1), num_mul(sgn, in->f_in.v));
        num_t F2 = num_add(num_mac2(share_ff[i], ff2, share_fb[i], fb2), num_mul(sgn, in->f_in.a));
        out->fd[i] = F0;
        /* hand targets, eq. 3-27 with the viscous term of 3-28 (sign as in 3-32/3-35, erratum):
         *   x_id = x_m + (F_id - c_i (v_i - v_m)) / k_i                          (a)
         * and its derivatives, which hold the arm's own acceleration and jerk:
         *   x'_id  = v_m + (F'_id  - c_i (a_i - a_m)) / k_i                        (b)
         *   x''_id = a_m + (F''_id - c_i (j_i - j_m)) / k_i                        (c)
         * Measuring a_i and j_i would be noise, and taking a_i from this step's
         * own command rings at the Nyquist rate. They come instead from the
         * designed arm error system (eq. 3-40), which the law itself enforces:
         * with e = x_id - x_i, e2 = -K_vid e1 - K_pid e and
         * e3 = (K_vid^2 - K_pid) e1 + K_vid K_pid e (e1, e2, e3: derivatives);
         * a_i = x''_id - e2 and j_i = x'''_id - e3 with x'''_id ~ j_m (the
         * deflection target changes slowly). (b) is then linear in x'_id:
         *   x'_id (1 + g) = B + g v_i,  g = (c/k) K_vid + (c/k)^2 (K_vid^2 - K_pid),
         *   B = v_m + F'/k - (c/k^2) F'' - ((c/k) K_pid + (c/k)^2 K_vid K_pid) e,
         * and (c) becomes x''_id = a_m + (F'' + c e3) / k. */
        const num_t ck = cfg->ck[i];
        num_t rel_v = num_sub(in->v[i], in->vm);
        out->xd[i] = num_add(in->xm, num_mul(num_sub(F0, num_mul(cfg->c[i], rel_v)), cfg->inv_k[i]));
        num_t e_i = num_sub(out->xd[i], in->x[i]);
        num_t B = num_add(in->vm, num_mul(num_sub(F1, num_mul(ck, F2)), cfg->inv_k[i]));
        B = num_sub(B, num_mul(cfg->e_gain[i], e_i));
        out->vd[i] = num_mul(num_add(B, num_mul(cfg->g[i], in->v[i])), cfg->inv_1pg[i]);
        num_t de_i = num_sub(out->vd[i], in->v[i]);
        num_t e3 = num_mac2(cfg->e3_de[i], de_i, cfg->e3_e[i], e_i);
        out->ad[i] = num_add(am, num_mul(num_add(F2, num_mul(cfg->c[i], e3)), cfg->inv_k[i]));
        out->e[i] = e_i;
        out->de[i] = de_i;
        /* eq. 3-29 on a linear axis (J = 1, H = W, no Coriolis or gravity along the rail):
         * u_i = W_i x''_id + F_id + K_vi (x'_id - x'_i) + K_pi (x_id - x_i) + friction model */
        num_t u = num_add(num_mul(cfg->W[i], out->ad[i]), F0);
        u = num_add(u, num_mac2(cfg->kv[i], out->de[i], cfg->kp[i], out->e[i]));
        if (cfg->friction_comp) {
            /* Coulomb friction opposes the velocity the arm will have: its
             * present velocity plus one period of its designed acceleration
             * a_i = x''_id - e2 (the target velocity can point the other way
             * while the damper term moves the target) */
            num_t e2 = num_neg(num_mac2(cfg->kvd[i], de_i, cfg->kpd[i], e_i));
            num_t v_next = num_add(in->v[i], num_mul(cfg->dt, num_sub(out->ad[i], e2)));
            u = num_add(u, num_add(num_mul(cfg->b[i], in->v[i]), ctl_coulomb(cfg->fc[i], v_next, cfg->inv_vel_eps)));
        }
        out->u[i] = u;
    }
}
