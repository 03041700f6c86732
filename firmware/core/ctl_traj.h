/* ctl_traj.h - jerk-continuous rest-to-rest moves (thesis 3.7.2, eq. 3-42).
 *
 * A move is a constant-velocity line whose two ends are blended by the
 * thesis's polynomial: over a blend of half-width T the fourth derivative is
 * +a, -a, +a on [-T,-T/2), [-T/2,T/2), [T/2,T], so jerk is continuous.
 * Thesis erratum: eq. 3-42 prints a = 4(V1 - V2)/T^3; integrating its own
 * profile shows the blend reaches V2 only with a = 4(V2 - V1)/T^3, used here.
 *
 * Reading of "distance D in time D_t with transition tau": the move starts at
 * rest at t = 0 and is at rest again at t = D_t; each blend lasts tau (= 2T);
 * the line passes through (tau/2, x0) and (D_t - tau/2, x0 + D), so its
 * velocity is D / (D_t - tau) and the peak acceleration is that over T.
 */
#ifndef CTL_TRAJ_H
#define CTL_TRAJ_H

#include "ctl_num.h"

#define CTL_TRAJ_MAX_PIECES 8

/* position and its first four derivatives at one instant */
typedef struct {
    num_t x, v, a, j, s;
} ctl_traj_sample_t;

/* one polynomial piece: state at t0 and a constant fourth derivative */
typedef struct {
    num_t t0, x, v, a, j, s;
} ctl_traj_piece_t;

typedef struct {
    uint8_t n;               /* pieces in use; 0 = hold at x_start */
    num_t x_start, x_end;    /* rest positions before t=0 and after t_end */
    num_t t_end;             /* end of the last piece */
    ctl_traj_piece_t p[CTL_TRAJ_MAX_PIECES];
} ctl_traj_t;

/* A trajectory that holds x forever. */
void ctl_traj_hold(ctl_traj_t *tr, num_t x);

/* Plan a rest-to-rest move of `distance` from x0 over [0, duration] with each
 * blend lasting `transition`. Returns false (and holds at x0) unless
 * 0 < transition <= duration / 2. */
bool ctl_traj_plan_move(ctl_traj_t *tr, num_t x0, num_t distance, num_t duration, num_t transition);

/* Sample the trajectory at time t (t < 0: rest at start; t >= t_end: rest at end). */
void ctl_traj_eval(const ctl_traj_t *tr, num_t t, ctl_traj_sample_t *out);

#endif
