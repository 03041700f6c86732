#include "ctl_traj.h"

/* state after running piece p for dt (Taylor series with constant snap) */
static void piece_advance(const ctl_traj_piece_t *p, num_t dt, ctl_traj_sample_t *o)
{
    num_t dt2 = num_mul(dt, dt);
    num_t dt3 = num_mul(dt2, dt);
    num_t dt4 = num_mul(dt3, dt);
    num_t half = num_ratio(1, 2), sixth = num_ratio(1, 6), r24 = num_ratio(1, 24);
    o->s = p->s;
    o->j = num_add(p->j, num_mul(p->s, dt));
    o->a = num_add(num_add(p->a, num_mul(p->j, dt)), num_mul3(p->s, dt2, half));
    o->v = num_add(num_add(p->v, num_mul(p->a, dt)),
                   num_add(num_mul3(p->j, dt2, half), num_mul3(p->s, dt3, sixth)));
    o->x = num_add(num_add(num_add(p->x, num_mul(p->v, dt)), num_mul3(p->a, dt2, half)),
                   num_add(num_mul3(p->j, dt3, sixth), num_mul3(p->s, dt4, r24)));
}

void ctl_traj_hold(ctl_traj_t *tr, num_t x)
{
    tr->n = 0;
    tr->x_start = x;
    tr->x_end = x;
    tr->t_end = num_zero();
}

/* append a piece starting at t0 from the end state of the previous one */
static void push(ctl_traj_t *tr, num_t t0, num_t snap, ctl_traj_sample_t *state)
{
    ctl_traj_piece_t *p = &tr->p[tr->n];
    if (tr->n > 0) {
        const ctl_traj_piece_t *q = &tr->p[tr->n - 1];
        piece_advance(q, num_sub(t0, q->t0), state);
    }
    p->t0 = t0;
    p->x = state->x;
    p->v = state->v;
    p->a = state->a;
    p->j = state->j;
    p->s = snap;
    tr->n++;
}

/* the three pieces of one blend of half-width T centred at tc, eq. 3-42 with
 * the corrected sign: alpha = 4 (V2 - V1) / T^3 */
static void push_blend(ctl_traj_t *tr, num_t tc, num_t T, num_t dv, ctl_traj_sample_t *st)
{
    num_t T3 = num_mul3(T, T, T);
    num_t alpha = num_div(num_mul(num_from_int(4), dv), T3); /* eq. 3-42 (erratum) */
    num_t halfT = num_mul(T, num_ratio(1, 2));
    push(tr, num_sub(tc, T), alpha, st);
    push(tr, num_sub(tc, halfT), num_neg(alpha), st);
    push(tr, num_add(tc, halfT), alpha, st);
}

bool ctl_traj_plan_move(ctl_traj_t *tr, num_t x0, num_t distance, num_t duration, num_t transition)
{
    ctl_traj_hold(tr, x0);
    num_t half = num_mul(duration, num_ratio(1, 2));
    if (transition > half) {
        /* a transition of exactly half the duration may round a few LSB above it */
        if (num_sub(transition, half) > num_mul(duration, num_ratio(1, 100000))) {
            return false;
        }
        transition = half;
    }
    if (!(transition > num_zero())) {
        return false;
    }
    num_t T = num_mul(transition, num_ratio(1, 2));
    num_t V = num_div(distance, num_sub(duration, transition));
    ctl_traj_sample_t st = {x0, num_zero(), num_zero(), num_zero(), num_zero()};
    push_blend(tr, T, T, V, &st);                                  /* 0 -> V */
    push(tr, transition, num_zero(), &st);                           /* cruise at V */
    push_blend(tr, num_sub(duration, T), T, num_neg(V), &st);        /* V -> 0 */
    tr->t_end = duration;
    tr->x_end = num_add(x0, distance); /* exact by construction; rounding of the pieces is not carried on */
    return true;
}

void ctl_traj_eval(const ctl_traj_t *tr, num_t t, ctl_traj_sample_t *out)
{
    if (tr->n == 0 || t < tr->p[0].t0) {
        out->x = tr->x_start;
        out->v = out->a = out->j = out->s = num_zero();
        return;
    }
    if (!(t < tr->t_end)) {
        out->x = tr->x_end;
        out->v = out->a = out->j = out->s = num_zero();
        return;
    }
    uint8_t k = 0;
    while (k + 1 < tr->n && !(t < tr->p[k + 1].t0)) {
        ++k;
    }
    piece_advance(&tr->p[k], num_sub(t, tr->p[k].t0), out);
}
