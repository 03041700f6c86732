#include <gtest/gtest.h>

#include <cmath>

#include "num_ref.hpp"

TEST(Num, multiplies_and_divides_to_the_format_resolution)
{
    const double tol = CTL_FIXED ? 1e-9 : 1e-6;
    // the product of the two represented values, rounded once
    const num_t a = N(1234.5678), b = N(-0.0012345);
    EXPECT_NEAR(D(num_mul(a, b)), D(a) * D(b), CTL_FIXED ? 2.4e-10 : 1e-6);
    EXPECT_NEAR(D(num_div(N(1.0), N(800.0))), 1.0 / 800.0, tol);
    EXPECT_NEAR(D(num_ratio(1, 3)), 1.0 / 3.0, tol);
    EXPECT_NEAR(D(num_from_decimal(244140625, -14)), 2.44140625e-6, CTL_FIXED ? 3e-10 : 1e-12);
    EXPECT_NEAR(D(num_exp_neg(N(0.25))), std::exp(-0.25), CTL_FIXED ? 1e-8 : 1e-6);
    EXPECT_NEAR(D(num_exp_neg(N(3.0))), std::exp(-3.0), CTL_FIXED ? 1e-8 : 1e-6);
    EXPECT_EQ(num_to_int(N(2.5)), 3);
    EXPECT_EQ(num_to_int(N(-2.5)), -3);
    EXPECT_NEAR((double)num_to_nano(num_from_decimal(-1, -3)), -1e6, CTL_FIXED ? 1.0 : 100.0);
}

#if CTL_FIXED
TEST(Num, fixed_point_saturates_instead_of_wrapping)
{
    num_t big = num_from_int(2000000000);
    EXPECT_EQ(num_mul(big, big), INT64_MAX);
    EXPECT_EQ(num_mul(big, num_neg(big)), -INT64_MAX);
    EXPECT_EQ(num_add(INT64_MAX - 5, num_from_int(1)), INT64_MAX);
    EXPECT_EQ(num_div(num_one(), num_zero()), INT64_MAX);
}
#endif
