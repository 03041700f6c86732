/* ctl_config.h - the controller's configuration: everything the step, the
 * requests and the pre-flight read, built once from the parameters (gains by
 * eq. 3-41, the allocation, the observers, the limits). Read-only between
 * parameter writes. */
#ifndef CTL_CONFIG_H
#define CTL_CONFIG_H

#include "ctl_coop.h"
#include "ctl_mode.h"
#include "ctl_observer.h"
#include "ctl_params.h"

struct ctl_ctrl_config {
    ctl_coop_config_t coop;
    ctl_obs_config_t obs_m, obs_arm;
    num_t obs_m_pole, obs_arm_pole; /* rad/s */
    num_t period;                 /* s */
    num_t m_per_count;            /* encoder scale */
    num_t force_per_amp, inv_force_per_amp, current_limit;
    num_t f_in, squeeze_ramp, approach_speed, contact_defl, fault_defl;
    num_t approach_accel[2];      /* m/s^2: a pad's inertia deflects its spring by a quarter of contact_defl at most */
    num_t grasp_margin, friction_safety, m_payload, mu, gravity;
    num_t move_duration, move_transition;
    num_t defl_limit;             /* min(fault_defl, spring_travel) - defl_margin: a plan stays inside */
    num_t current_plan;           /* current_headroom * current_limit: a plan stays inside */
    num_t travel_min, travel_max, press_limit;
    uint32_t sensor_timeout;
    bool dob;                     /* disturbance-observer compensation of the arms */
    bool law_check;               /* refuse a law that is unstable on elastic tips (ctl.law_check) */
};

/* Build the configuration from parameters (gains by eq. 3-41, observer gains). */
void ctl_ctrl_configure(const ctl_params_t *p, num_t period, ctl_ctrl_config_t *cfg);

#endif
