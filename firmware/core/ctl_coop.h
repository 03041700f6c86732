/* ctl_coop.h - the cooperative law for two 1-DOF arms with elastic tips
 * (thesis 3.6 specialised to one axis; docs/control-law.md).
 *
 * Axis x along the rail; arm 1 on the left pushes the payload with
 * F_1 = k_1 (x_1 - x_m) + c_1 (v_1 - v_m) > 0, arm 2 on the right with F_2 < 0.
 * The step is pure: estimates and targets in, forces and targets out.
 */
#ifndef CTL_COOP_H
#define CTL_COOP_H

#include "ctl_num.h"
#include "ctl_traj.h"

typedef struct {
    /* model */
    num_t M;                 /* payload + pads [kg] */
    num_t W[2];              /* effective axis masses [kg] */
    num_t k[2], c[2];        /* tip springs [N/m], [N s/m] */
    num_t b[2], fc[2];       /* rail friction [N s/m], [N] */
    num_t vel_eps;           /* Coulomb compensation fades below this [m/s] */
    num_t dt;                /* control period [s] */
    bool friction_comp;
    /* designed error systems (eq. 3-40) */
    num_t kpmd, kvmd, kpd[2], kvd[2];
    /* allocation: arm 1's share of the feedforward and feedback parts */
    num_t alpha_ff, alpha_fb;
    /* derived by ctl_coop_derive (eq. 3-41) */
    num_t kpm, kvm, kp[2], kv[2], inv_k[2], inv_W[2], inv_M, inv_vel_eps;
    num_t ck[2], g[2], inv_1pg[2], e_gain[2], e3_de[2], e3_e[2]; /* hand-target derivative constants */
} ctl_coop_config_t;

typedef struct {
    ctl_traj_sample_t target;   /* x_md and derivatives */
    ctl_traj_sample_t f_in;     /* internal force and derivatives */
    num_t xm, vm, am;           /* payload estimate */
    num_t x[2], v[2], a[2];     /* hand estimates */
    num_t fb_limit;             /* > 0: the feedback part of F_md is clamped to +-fb_limit (a press limit) */
} ctl_coop_in_t;

typedef struct {
    num_t u[2];                 /* force command on each carriage [N] (eq. 3-29) */
    num_t fmd;                  /* net force on the payload (eq. 3-30) */
    num_t fd[2];                /* allocated hand forces */
    num_t xd[2], vd[2], ad[2];  /* hand targets (eq. 3-27/3-28) */
    num_t e[2], de[2];          /* arm errors x_id - x_i */
    num_t em, dem;              /* payload error x_md - x_m */
} ctl_coop_out_t;

/* Allocation shares of arm 1 (3.4) from the parameters ctl.alloc and
 * ctl.alloc_fb: alloc < 0 means stiffness-proportional, k1 / (k1 + k2);
 * alloc_fb < -1.5 means the feedback part is shared as the feedforward. */
void ctl_alloc_shares(num_t alloc, num_t alloc_fb, num_t k1, num_t k2, num_t *alpha_ff, num_t *alpha_fb);

/* Derive the feedback gains from the designed poles and the model (eq. 3-41). */
void ctl_coop_derive(ctl_coop_config_t *cfg);

/* One control step of the elastic cooperative law. */
void ctl_coop_step(const ctl_coop_config_t *cfg, const ctl_coop_in_t *in, ctl_coop_out_t *out);

/* Coulomb compensation: fc * clamp(v * inv_vel_eps, -1, 1). */
num_t ctl_coulomb(num_t fc, num_t v, num_t inv_vel_eps);

#endif
