// Trajectory of thesis 3.7.2 (eq. 3-42): held against the thesis's own
// printed position formulas, with the sign of alpha corrected (erratum).
#include <gtest/gtest.h>

#include <cmath>

#include "num_ref.hpp"
extern "C" {
#include "ctl_traj.h"
}

namespace {
const double tol_x = CTL_FIXED ? 1e-8 : 2e-6;

// the thesis's printed x_d(t) over one blend (-T..T, via point at 0), alpha given
double thesis_x(double t, double T, double V1, double alpha)
{
    if (t < -T / 2) {
        return alpha * std::pow(t + T, 4) / 24 + V1 * (t + T);
    }
    if (t <= T / 2) {
        return -alpha * std::pow(t, 4) / 24 + alpha * T * T / 8 * std::pow(t + T / 2, 2) + V1 * (t + T) +
               alpha * std::pow(T, 4) / 192;
    }
    return alpha * std::pow(t - T, 4) / 24 + alpha * std::pow(T, 3) / 4 * t + V1 * (t + T);
}
}  // namespace

TEST(Traj, blend_matches_thesis_formulas_with_corrected_alpha)
{
    ctl_traj_t tr;
    ASSERT_TRUE(ctl_traj_plan_move(&tr, N(0), N(0.1), N(1.0), N(0.2)));
    const double T = 0.1, V = 0.1 / 0.8;
    const double alpha = 4 * (V - 0) / (T * T * T); /* eq. 3-42 corrected: 4 (V2 - V1) / T^3 */
    for (double t = 0; t <= 0.2; t += 0.005) {
        ctl_traj_sample_t s;
        ctl_traj_eval(&tr, N(t), &s);
        EXPECT_NEAR(D(s.x), thesis_x(t - T, T, 0, alpha), tol_x) << "t=" << t;
    }
}

TEST(Traj, follows_the_corrected_alpha_not_the_printed_one)
{
    // erratum of eq. 3-42: the printed alpha = 4 (V1 - V2) / T^3 makes the
    // thesis's own position formulas end the blend at 2 V1 - V2; the planned
    // blend must follow the formulas with alpha = 4 (V2 - V1) / T^3 and reach V2
    const double V1 = 0.0, V2 = 0.1 / 0.8, T = 0.1, h = 1e-6;
    const double printed = 4 * (V1 - V2) / (T * T * T), corrected = -printed;
    auto thesis_v = [&](double t, double alpha) { return (thesis_x(t + h, T, V1, alpha) - thesis_x(t - h, T, V1, alpha)) / (2 * h); };
    ctl_traj_t tr;
    ASSERT_TRUE(ctl_traj_plan_move(&tr, N(0), N(0.1), N(1.0), N(0.2)));
    ctl_traj_sample_t s;
    ctl_traj_eval(&tr, N(2 * T - 1e-4), &s); /* just before the blend's end (t = T from its centre) */
    EXPECT_NEAR(D(s.v), thesis_v(T - 1e-4, corrected), 1e-5);
    EXPECT_NEAR(D(s.v), V2, 1e-4);
    // the printed sign's formulas end elsewhere: 2 V1 - V2, far from what the code plans
    EXPECT_NEAR(thesis_v(T - 1e-4, printed), 2 * V1 - V2, 1e-4);
    EXPECT_GT(std::fabs(D(s.v) - thesis_v(T - 1e-4, printed)), 0.2);
}

TEST(Traj, move_is_rest_to_rest_with_the_planned_distance_and_peak_acceleration)
{
    ctl_traj_t tr;
    ASSERT_TRUE(ctl_traj_plan_move(&tr, N(0.02), N(0.1), N(1.0), N(0.2)));
    ctl_traj_sample_t s;
    ctl_traj_eval(&tr, N(1.0 - 1e-6), &s);
    EXPECT_NEAR(D(s.x), 0.12, 1e-6);
    EXPECT_NEAR(D(s.v), 0.0, 1e-5);
    ctl_traj_eval(&tr, N(0.1), &s); /* blend centre: peak acceleration V / T */
    EXPECT_NEAR(D(s.a), 1.25, 1e-4);
    ctl_traj_eval(&tr, N(0.5), &s);
    EXPECT_NEAR(D(s.v), 0.125, 1e-6);
    EXPECT_NEAR(D(s.a), 0.0, CTL_FIXED ? 1e-6 : 1e-5);
}

TEST(Traj, jerk_is_continuous_everywhere)
{
    ctl_traj_t tr;
    ASSERT_TRUE(ctl_traj_plan_move(&tr, N(0), N(0.1), N(1.0), N(0.2)));
    double prev = 0, maxstep = 0;
    for (double t = 0; t <= 1.0; t += 1e-4) {
        ctl_traj_sample_t s;
        ctl_traj_eval(&tr, N(t), &s);
        if (t > 0) {
            maxstep = std::max(maxstep, std::fabs(D(s.j) - prev));
        }
        prev = D(s.j);
    }
    // snap is at most alpha = 500 m/s^4: a continuous jerk moves < 0.06 m/s^3 in 0.1 ms
    EXPECT_LT(maxstep, 0.06);
}

TEST(Traj, refuses_a_transition_longer_than_half_the_move)
{
    ctl_traj_t tr;
    EXPECT_FALSE(ctl_traj_plan_move(&tr, N(0), N(0.1), N(1.0), N(0.6)));
    EXPECT_FALSE(ctl_traj_plan_move(&tr, N(0), N(0.1), N(1.0), N(0.0)));
}
