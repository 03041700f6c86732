#include <gtest/gtest.h>

#include "num_ref.hpp"
extern "C" {
#include "ctl_params.h"
}

TEST(Params, defaults_come_from_the_schema)
{
    ctl_params_t p;
    ctl_params_defaults(&p);
    int32_t i = ctl_param_find("ctl.kpmd");
    ASSERT_GE(i, 0);
    EXPECT_NEAR(D(p.v[i]), 900, 1e-6);
    EXPECT_NEAR(D(p.v[ctl_param_find("model.enc_m_per_count")]), 0.01 / 4096, 3e-10);
    EXPECT_EQ(ctl_param_find("plant.k1"), -1); /* the plant's truth is not the firmware's */
}

TEST(Params, out_of_range_write_is_refused_and_changes_nothing)
{
    ctl_params_t p;
    ctl_params_defaults(&p);
    int32_t i = ctl_param_find("ctl.f_in");
    num_t before = p.v[i];
    EXPECT_EQ(ctl_params_write(&p, (uint32_t)i, 501, -1), CTL_PARAM_OUT_OF_RANGE); /* 50.1 > 50 (params.csv) */
    EXPECT_EQ(ctl_params_write(&p, (uint32_t)i, -1, -3), CTL_PARAM_OUT_OF_RANGE);   /* below 0 */
    EXPECT_EQ(p.v[i], before);
    EXPECT_EQ(ctl_params_write(&p, (uint32_t)i, 500, -1), CTL_PARAM_OK); /* exactly the maximum */
    EXPECT_NEAR(D(p.v[i]), 50.0, 1e-9);
    EXPECT_EQ(ctl_params_write(&p, 250, 1, 0), CTL_PARAM_UNKNOWN);
}
