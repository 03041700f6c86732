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

TEST(Num, square_roots_are_right_to_the_format_across_the_range_and_zero_below_it)
{
    // the format's own range: Q31.32 from 2^-32 to 2^31; float to 1e38 (a start that cast the value to an
    // integer was undefined from 2^64 on)
    const double top = CTL_FIXED ? 2.0e9 : 1.0e30;
    for (double v : {1e-8, 2.5e-3, 0.25, 1.0, 2.0, 800.0, 3.7e4, 1.0e6, 2.5e7, top}) {
        const double want = std::sqrt(v);
        const double tol = CTL_FIXED ? 1e-9 * want + 2.4e-10 * (1 + 1 / want) : 3e-7 * want;
        EXPECT_NEAR(D(num_sqrt(N(v))), want, tol) << v;
    }
    EXPECT_EQ(D(num_sqrt(N(0.0))), 0.0);
    EXPECT_EQ(D(num_sqrt(N(-4.0))), 0.0);
#if !CTL_FIXED
    EXPECT_EQ(D(num_sqrt((num_t)NAN)), 0.0);
    EXPECT_TRUE(std::isfinite(D(num_sqrt((num_t)INFINITY))));
#endif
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

TEST(Num, the_int32_rails_convert_inside_the_range_and_back_in_both_builds)
{
    // INT32_MIN as an integer and as a decimal: -2^31, which the fixed build can hold only as NUM_MIN
    // (INT64_MIN is outside its symmetric range); back to int32 both give INT32_MIN
    EXPECT_NEAR(D(num_from_int(INT32_MIN)), -2147483648.0, 1e-9 * 2147483648.0);
    EXPECT_NEAR(D(num_from_decimal(INT32_MIN, 0)), -2147483648.0, 1e-9 * 2147483648.0);
    EXPECT_EQ(num_to_int(num_from_int(INT32_MIN)), INT32_MIN);
    EXPECT_EQ(num_to_int(num_from_int(INT32_MAX)), INT32_MAX);
    EXPECT_EQ(num_to_int(num_neg(num_from_int(INT32_MIN))), INT32_MAX);  // +2^31 saturates
    // beyond the range: saturated, with the sign (float: the int32 rails of num_to_int)
    EXPECT_EQ(num_to_int(num_from_decimal(INT32_MIN, 127)), INT32_MIN);
    EXPECT_EQ(num_to_int(num_from_decimal(INT32_MAX, 127)), INT32_MAX);
    EXPECT_EQ(num_to_int(num_from_decimal(INT32_MIN, 9)), INT32_MIN);
    // far below the resolution: zero
    EXPECT_EQ(num_to_int(num_from_decimal(INT32_MIN, -128)), 0);
    EXPECT_EQ(num_to_int(num_from_decimal(INT32_MAX, -128)), 0);
    // -2.147483648 m exactly representable to the format's resolution
    EXPECT_NEAR(D(num_from_decimal(INT32_MIN, -9)), -2.147483648, CTL_FIXED ? 3e-10 : 3e-7);
}

#if CTL_FIXED
TEST(Num, fixed_point_rails_stay_inside_the_symmetric_range)
{
    EXPECT_EQ(num_from_int(INT32_MIN), NUM_MIN);
    EXPECT_EQ(num_from_decimal(INT32_MIN, 0), NUM_MIN);
    EXPECT_EQ(num_to_int(NUM_MAX), INT32_MAX);  // the rounding add overflowed here: INT32_MIN came back
    EXPECT_EQ(num_to_int(NUM_MIN), INT32_MIN);
    EXPECT_EQ(num_neg(INT64_MIN), NUM_MAX);
    EXPECT_EQ(num_mul(INT64_MIN, num_one()), NUM_MIN);
    EXPECT_EQ(num_div(INT64_MIN, num_one()), NUM_MIN);
    EXPECT_EQ(num_div_int(NUM_MIN, -1), NUM_MAX);
    EXPECT_EQ(num_ratio(INT32_MIN, -1), NUM_MAX);
}
#else
TEST(Num, float_conversions_take_nan_to_zero_and_infinities_to_the_rails)
{
    const num_t inf = (num_t)1e30 * (num_t)1e30;
    EXPECT_EQ(num_to_int(inf), INT32_MAX);
    EXPECT_EQ(num_to_int(-inf), INT32_MIN);
    EXPECT_EQ(num_to_int(inf - inf), 0);
    // num_to_nano saturates where the fixed build does (9e9 units), UBSan-clean (fuzz_frames_float found it)
    EXPECT_EQ(num_to_nano(inf), INT64_MAX);
    EXPECT_EQ(num_to_nano(-inf), -INT64_MAX);
    EXPECT_EQ(num_to_nano((num_t)1e12), INT64_MAX);
    EXPECT_EQ(num_to_nano(inf - inf), 0);
}
#endif
