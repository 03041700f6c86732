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

/* the cooperative law the controller runs (ctl.law; ctl_laws.c, docs/laws.md) */
typedef enum {
    CTL_LAW_ELASTIC = 0,              /* 3.6: the thesis's law, hand targets from the springs */
    CTL_LAW_RIGID = 1,                /* 3.5: the rigid-arm law, the springs ignored */
    CTL_LAW_VIRTUAL_TARGET = 2,       /* 3.2.2 (1): both arms PD toward targets inside the payload */
    CTL_LAW_LEADER_FOLLOWER = 3,      /* 3.2.2 (2): arm 1 leads in position, arm 2 follows in force */
    CTL_LAW_LEADER_FOLLOWER_KIM = 4,  /* (2) with the leader's internal-force offset cancelled */
    CTL_LAW_LEADER_FOLLOWER_TRAJ = 5, /* 3.4.2 example 2: the follower also on the trajectory */
    CTL_LAW_COUNT = 6,
} ctl_law_t;

typedef struct {
    ctl_law_t law;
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
    /* derived by ctl_law_derive for the other laws */
    num_t kpm_rigid, kvm_rigid;  /* eq. 3-24: (M + W_1 + W_2) K_pmd, ... K_vmd */
    num_t vt_compliance[2];      /* virtual target: 1/k_i + 1/K_pi, the offset per newton of squeeze */
    /* what the pre-flight assumes of the law: arm 1's share of the payload's inertial force (and of a
     * feedback force), and how far the springs may overshoot it (1: the law places the payload's poles) */
    num_t check_share, check_share_fb, check_gain;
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

/* What the pre-flight assumes of a law (check_share, check_share_fb,
 * check_gain above) from the allocation's shares and the model's springs; the
 * HIL derives its scenarios' sizes from the same picture. */
void ctl_law_check_picture(ctl_law_t law, num_t alpha_ff, num_t alpha_fb, num_t k1, num_t k2, num_t *share,
                           num_t *share_fb, num_t *gain);

/* Derive the gains of cfg->law (eq. 3-41, and 3-24 for the rigid law);
 * the leader/follower of 3.4.2 sets the allocation to its extreme first. */
void ctl_law_derive(ctl_coop_config_t *cfg);

/* One control step of cfg->law (ctl_coop_step for the elastic law). */
void ctl_law_step(const ctl_coop_config_t *cfg, const ctl_coop_in_t *in, ctl_coop_out_t *out);

/* Coulomb compensation: fc * clamp(v * inv_vel_eps, -1, 1). */
num_t ctl_coulomb(num_t fc, num_t v, num_t inv_vel_eps);

#endif
