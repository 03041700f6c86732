/* ctl_observer.h - a three-state predictor observer for one body on the rail:
 * position x, velocity v and an unknown acceleration w (external force / mass,
 * model error), measuring x once per period T with a known acceleration input.
 *
 *   x+ = x + T v + T^2/2 (a + w) + l1 (y - x)
 *   v+ = v + T (a + w)           + l2 (y - x)
 *   w+ = w                       + l3 (y - x)
 *
 * After a step the state estimates the body at the NEXT sample time, which is
 * when the command computed now takes effect (one period of transport delay).
 * Gains place all three error poles at z = exp(-p T): with b = 1 - z,
 * l1 = 3b, l2 = b^2 (6 - b) / (2T), l3 = b^3 / T^2.
 */
#ifndef CTL_OBSERVER_H
#define CTL_OBSERVER_H

#include "ctl_num.h"

typedef struct {
    num_t T, half_T2, l1, l2, l3;
} ctl_obs_config_t;

typedef struct {
    num_t x, v, w;
} ctl_obs_state_t;

/* Gains for the triple pole -pole (rad/s) at period T (s). */
void ctl_obs_configure(ctl_obs_config_t *cfg, num_t pole, num_t T);

/* Start at rest at x with no unknown acceleration. */
void ctl_obs_reset(ctl_obs_state_t *st, num_t x);

/* One period: measurement y (at this sample), known acceleration a held until
 * the next sample; afterwards st predicts the next sample. */
void ctl_obs_step(const ctl_obs_config_t *cfg, ctl_obs_state_t *st, num_t y, num_t a);

#endif
