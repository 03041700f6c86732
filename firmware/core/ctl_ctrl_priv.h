/* ctl_ctrl_priv.h - what the controller's step (ctl_ctrl.c) and its host
 * requests (ctl_plan.c) share; not part of the core's interface. */
#ifndef CTL_CTRL_PRIV_H
#define CTL_CTRL_PRIV_H

#include "ctl_ctrl.h"

/* Enter mode m; its clock starts at zero. */
void ctl_ctrl_enter(ctl_ctrl_state_t *st, ctl_mode_t m);

/* Enter FAULT with reason f, unless already there (the first reason stays). */
void ctl_ctrl_fault(ctl_ctrl_state_t *st, ctl_fault_t f);

/* The payload is (being) held in mode m. */
bool ctl_ctrl_holding(ctl_mode_t m);

/* Start a jerk-continuous ramp of the internal force from `from` to `to`
 * over ctl.squeeze_ramp (eq. 3-42 profile). */
void ctl_ctrl_ramp_fin(const ctl_ctrl_config_t *cfg, ctl_ctrl_state_t *st, num_t from, num_t to);

#endif
