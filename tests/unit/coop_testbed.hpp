// The default testbed's model and designed poles (params.csv) as a law's
// configuration, for the unit tests of the laws; friction compensation off.
#pragma once

#include "num_ref.hpp"
extern "C" {
#include "ctl_coop.h"
}

inline ctl_coop_config_t coop_testbed(ctl_law_t law = CTL_LAW_ELASTIC)
{
    ctl_coop_config_t c{};
    c.law = law;
    c.M = N(0.6);
    c.W[0] = c.W[1] = N(4.7479);
    c.k[0] = N(800);
    c.k[1] = N(1200);
    c.c[0] = c.c[1] = N(2);
    c.vel_eps = N(0.002);
    c.dt = N(0.001);
    c.friction_comp = false;
    c.kpmd = N(900);
    c.kvmd = N(60);
    c.kpd[0] = c.kpd[1] = N(1e4);
    c.kvd[0] = c.kvd[1] = N(200);
    c.alpha_ff = c.alpha_fb = N(0.5);
    ctl_law_derive(&c);
    return c;
}
