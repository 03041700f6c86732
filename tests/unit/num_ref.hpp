// Helpers for holding either numeric build of the core against double references.
#pragma once
extern "C" {
#include "ctl_num.h"
}

inline double D(num_t v)
{
#if CTL_FIXED
    return (double)v / 4294967296.0;
#else
    return (double)v;
#endif
}

inline num_t N(double v)
{
#if CTL_FIXED
    return (num_t)(v * 4294967296.0 + (v >= 0 ? 0.5 : -0.5));
#else
    return (num_t)v;
#endif
}
