#include "ctl_observer.h"

void ctl_obs_configure(ctl_obs_config_t *cfg, num_t pole, num_t T)
{
    num_t b = num_sub(num_one(), num_exp_neg(num_mul(pole, T)));
    num_t b2 = num_mul(b, b);
    cfg->T = T;
    cfg->half_T2 = num_mul3(T, T, num_ratio(1, 2));
    cfg->l1 = num_mul(num_from_int(3), b);
    cfg->l2 = num_div(num_mul(b2, num_sub(num_from_int(6), b)), num_mul(num_from_int(2), T));
    cfg->l3 = num_div(num_mul(b2, b), num_mul(T, T));
}

void ctl_obs_reset(ctl_obs_state_t *st, num_t x)
{
    st->x = x;
    st->v = num_zero();
    st->w = num_zero();
}

void ctl_obs_step(const ctl_obs_config_t *cfg, ctl_obs_state_t *st, num_t y, num_t a)
{
    num_t r = num_sub(y, st->x);
    num_t acc = num_add(a, st->w);
    num_t x = num_add(num_add(st->x, num_mul(cfg->T, st->v)), num_add(num_mul(cfg->half_T2, acc), num_mul(cfg->l1, r)));
    num_t v = num_add(num_add(st->v, num_mul(cfg->T, acc)), num_mul(cfg->l2, r));
    st->w = num_add(st->w, num_mul(cfg->l3, r));
    st->x = x;
    st->v = v;
}
