// The pre-flight check: what cannot be done is refused before anything
// moves, naming the limit, the shortfall and when. Expected values from the
// testbed's physics (docs/control-law.md), not from the code.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "num_ref.hpp"
extern "C" {
#include "ctl_ctrl.h"
#include "ctl_request.h"
}

#include "core_testbed.hpp"


TEST(Preflight, refuses_a_move_that_would_drop_the_payload_naming_pad1_and_when)
{
    // leader/follower extreme of the allocation (3.4.2): arm 1 carries the whole net
    // force; stiff springs and a large current limit leave the pad's push the binding limit
    Testbed s({{"ctl.alloc", "1"}, {"model.k1", "20000"}, {"model.k2", "20000"}, {"model.current_limit", "100"},
               {"ctl.travel_max", "1"}});
    // 0.3 m in 0.5 s with 0.1 s blends: V = 0.75 m/s, peak |a| = V/T = 15 m/s^2.
    // Decelerating, pad 1 pushes F_in - M a = F_in - 9 N: with F_in = 12 N it keeps 3 N;
    // with F_in = 2 N it would pull 7 N, 8 N short of the 1 N margin, at t = 0.45 s.
    ctl_traj_t tr;
    ASSERT_TRUE(ctl_traj_plan_move(&tr, N(0), N(0.3), N(0.5), N(0.1)));
    ctl_grasp_report_t rep;
    EXPECT_TRUE(ctl_grasp_check(&s.cfg, &tr, N(12), N(0), false, &rep)) << rep.limit;
    EXPECT_FALSE(ctl_grasp_check(&s.cfg, &tr, N(2), N(0), false, &rep));
    EXPECT_EQ(rep.limit, CTL_LIMIT_PAD1_PUSH);
    EXPECT_NEAR(D(rep.required) - D(rep.value), 1.0 - (2.0 - kM * 15.0), 0.02);
    EXPECT_NEAR(D(rep.at_time), 0.45, 0.002); /* the second blend's centre */
}

TEST(Preflight, refuses_a_squeeze_that_friction_cannot_hold_the_weight_with)
{
    Testbed s;
    ctl_grasp_report_t rep;
    // mu (N1 + N2) = 0.6 * 2 * 3.5 = 4.2 N < 1.2 * 0.5 * 9.81 = 5.886 N
    EXPECT_FALSE(ctl_check_squeeze(&s.cfg, N(3.5), &rep));
    EXPECT_EQ(rep.limit, CTL_LIMIT_FRICTION);
    EXPECT_NEAR(D(rep.required), 5.886, 1e-3);
    EXPECT_NEAR(D(rep.value), 4.2, 1e-3);
    EXPECT_TRUE(ctl_check_squeeze(&s.cfg, N(8), &rep));
}

TEST(Preflight, refuses_a_move_that_would_deflect_a_spring_past_its_limit)
{
    Testbed s({{"ctl.alloc", "1"}, {"model.current_limit", "100"}});
    // the same move, F_in = 12 N: accelerating, spring 1 carries 12 + 0.6 * 15 = 21 N,
    // 26.25 mm on 800 N/m, past min(fault 18 mm, travel 20 mm) - 1 mm = 17 mm
    ctl_traj_t tr;
    ASSERT_TRUE(ctl_traj_plan_move(&tr, N(0), N(0.3), N(0.5), N(0.1)));
    ctl_grasp_report_t rep;
    EXPECT_FALSE(ctl_grasp_check(&s.cfg, &tr, N(12), N(0), false, &rep));
    EXPECT_EQ(rep.limit, CTL_LIMIT_DEFLECTION1);
    EXPECT_NEAR(D(rep.value), 21.0 / 800, 2e-4);
    EXPECT_NEAR(D(rep.required), 0.017, 1e-6);
    EXPECT_NEAR(D(rep.at_time), 0.05, 0.002); /* the first blend's centre */
}

TEST(Preflight, refuses_a_move_that_needs_more_current_than_the_headroom)
{
    Testbed s({{"model.k1", "20000"}, {"model.k2", "20000"}});
    // 0.3 m in 0.3 s with 0.05 s blends: V = 1.2 m/s, peak a = V / 0.025 = 48 m/s^2:
    // W a alone is 228 N, 7.3 A, beyond 0.8 of the 5 A limit
    ctl_traj_t tr;
    ASSERT_TRUE(ctl_traj_plan_move(&tr, N(0), N(0.3), N(0.3), N(0.05)));
    ctl_grasp_report_t rep;
    EXPECT_FALSE(ctl_grasp_check(&s.cfg, &tr, N(30), N(0), false, &rep));
    ASSERT_TRUE(rep.limit == CTL_LIMIT_CURRENT1 || rep.limit == CTL_LIMIT_CURRENT2) << rep.limit;
    EXPECT_NEAR(D(rep.required), 4.0, 1e-6);
    EXPECT_GT(D(rep.value), kW * 48 / kFpa);
}

TEST(Preflight, refuses_a_move_out_of_the_travel)
{
    Testbed s;
    ctl_traj_t tr;
    ASSERT_TRUE(ctl_traj_plan_move(&tr, N(0), N(0.5), N(5), N(1)));
    ctl_grasp_report_t rep;
    EXPECT_FALSE(ctl_grasp_check(&s.cfg, &tr, N(8), N(0), false, &rep));
    EXPECT_EQ(rep.limit, CTL_LIMIT_TRAVEL);
    EXPECT_NEAR(D(rep.value) - D(rep.required), 0.2, 1e-3); /* ends 0.2 m past ctl.travel_max = 0.3 m */
    EXPECT_NEAR(D(rep.at_time), 5.0, 0.05); /* the end, where the target comes to rest */
}

TEST(Preflight, a_step_counts_the_jump_of_the_hand_targets_in_the_current)
{
    Testbed s;
    // a 10 mm step: K_pm d = 5.4 N of feedback at once; each hand target jumps by
    // 2.7 N / k_i, which K_pi = W K_pid - k_i (~4.7e4 N/m) turns into ~160 N on axis 1
    ctl_traj_t tr;
    ctl_traj_hold(&tr, N(0.01));
    ctl_grasp_report_t rep;
    EXPECT_TRUE(ctl_grasp_check(&s.cfg, &tr, N(8), N(5.4), false, &rep));
    EXPECT_FALSE(ctl_grasp_check(&s.cfg, &tr, N(8), N(5.4), true, &rep));
    EXPECT_EQ(rep.limit, CTL_LIMIT_CURRENT1);
    EXPECT_NEAR(D(rep.value), (kW * 1e4 - 800) * 2.7 / 800 / kFpa, 0.4);
}

TEST(Preflight, refuses_gains_whose_arms_are_not_faster_than_the_payload)
{
    Testbed ok;
    ctl_grasp_report_t rep;
    EXPECT_TRUE(ctl_check_gains(&ok.cfg, &rep)); /* arms -100 (double), payload -30 (double): 3.3x */
    Testbed slow({{"ctl.kp1d", "900"}, {"ctl.kv1d", "60"}});
    EXPECT_FALSE(ctl_check_gains(&slow.cfg, &rep));
    EXPECT_EQ(rep.limit, CTL_LIMIT_ARMS_NOT_FASTER);
    EXPECT_NEAR(D(rep.value), 30, 1e-3);     /* the arm's slowest pole */
    EXPECT_NEAR(D(rep.required), 60, 1e-3);  /* 2x the payload's slowest */
    Testbed fast({{"ctl.kp1d", "1e6"}, {"ctl.kv1d", "2000"}});  /* -1000: beyond 0.25 / T */
    EXPECT_FALSE(ctl_check_gains(&fast.cfg, &rep));
    EXPECT_EQ(rep.limit, CTL_LIMIT_SAMPLING);
}

TEST(Preflight, the_observers_follow_the_poles_unless_set)
{
    // defaults: 4 x 30 = 120 and 3 x 100 < 600: the minimums
    Testbed d;
    EXPECT_NEAR(D(d.cfg.obs_m_pole), 120, 1e-3);
    EXPECT_NEAR(D(d.cfg.obs_arm_pole), 600, 1e-3);
    // stiff springs on a light payload: the payload's mode sqrt(6500 / 0.25) = 161 rad/s
    Testbed stiff({{"model.k1", "2500"}, {"model.k2", "4000"}, {"model.M", "0.25"}});
    EXPECT_NEAR(D(stiff.cfg.obs_m_pole), 2 * std::sqrt(6500 / 0.25), 0.01);
    ctl_grasp_report_t rep;
    EXPECT_TRUE(ctl_check_gains(&stiff.cfg, &rep));
    // set too slow by hand, the same testbed is refused
    Testbed slow_obs({{"model.k1", "2500"}, {"model.k2", "4000"}, {"model.M", "0.25"}, {"ctl.obs_pole", "120"}});
    EXPECT_FALSE(ctl_check_gains(&slow_obs.cfg, &rep));
    EXPECT_EQ(rep.limit, CTL_LIMIT_OBSERVER);
}

TEST(Preflight, refuses_a_grasp_and_a_squeeze_change_that_cannot_hold)
{
    Testbed s({{"ctl.f_in", "3"}});
    ctl_ctrl_state_t st;
    ctl_ctrl_init(&st);
    ctl_grasp_report_t rep;
    bool wrong = false;
    EXPECT_FALSE(ctl_ctrl_request_mode(&s.cfg, &st, CTL_MODE_GRASP, &rep, &wrong));
    EXPECT_FALSE(wrong);
    EXPECT_EQ(rep.limit, CTL_LIMIT_FRICTION);
    EXPECT_EQ(st.mode, CTL_MODE_IDLE); /* nothing moved */
    Testbed good;
    st.mode = CTL_MODE_HOLD;
    EXPECT_FALSE(ctl_ctrl_param_allowed(&good.cfg, &st, (uint32_t)ctl_param_find("ctl.f_in"), N(3), &rep));
    EXPECT_EQ(rep.limit, CTL_LIMIT_FRICTION);
    EXPECT_TRUE(ctl_ctrl_param_allowed(&good.cfg, &st, (uint32_t)ctl_param_find("ctl.f_in"), N(6), &rep));
    st.mode = CTL_MODE_IDLE; /* not holding: any squeeze may be set for the next grasp */
    EXPECT_TRUE(ctl_ctrl_param_allowed(&good.cfg, &st, (uint32_t)ctl_param_find("ctl.f_in"), N(3), &rep));
}

TEST(Preflight, a_grasp_whose_squeeze_the_springs_cannot_give_is_refused_for_that_whatever_the_gains)
{
    // 8 N on a 100 N/m spring: 80 mm, beyond the 17 mm its travel leaves; and arms no faster than the payload
    Testbed s({{"model.k1", "100"}, {"ctl.kp1d", "900"}, {"ctl.kv1d", "60"}});
    ctl_ctrl_state_t st;
    ctl_ctrl_init(&st);
    ctl_grasp_report_t rep;
    bool wrong = false;
    EXPECT_FALSE(ctl_check_gains(&s.cfg, &rep));
    EXPECT_FALSE(ctl_ctrl_request_mode(&s.cfg, &st, CTL_MODE_GRASP, &rep, &wrong));
    EXPECT_EQ(rep.limit, CTL_LIMIT_DEFLECTION1);
    EXPECT_NEAR(D(rep.value), 8.0 / 100, 1e-6);
    EXPECT_NEAR(D(rep.required), 0.018 - 0.001, 1e-6);
    EXPECT_EQ(st.mode, CTL_MODE_IDLE);
}

TEST(Preflight, a_move_checked_a_slice_per_cycle_is_refused_where_and_when_the_whole_check_says)
{
    // the pad-1 case above, checked as the node does it: 16 instants per cycle. A 0.5 s move at
    // 1 kHz has 501 instants (both ends): ceil(501 / 16) = 32 slices, the same breach at 0.45 s.
    Testbed s({{"ctl.alloc", "1"}, {"model.k1", "20000"}, {"model.k2", "20000"}, {"model.current_limit", "100"},
               {"ctl.travel_max", "1"}});
    ctl_traj_t tr;
    ASSERT_TRUE(ctl_traj_plan_move(&tr, N(0), N(0.3), N(0.5), N(0.1)));
    ctl_grasp_report_t whole;
    ASSERT_FALSE(ctl_grasp_check(&s.cfg, &tr, N(2), N(0), false, &whole));
    ctl_check_job_t j;
    ctl_grasp_check_begin(&j, &tr, N(2), N(0), false);
    int slices = 1;
    while (!ctl_grasp_check_slice(&s.cfg, &j, CTL_CHECK_POINTS_PER_CYCLE)) {
        ++slices;
    }
    EXPECT_EQ(slices, 32);
    EXPECT_EQ(j.rep.limit, CTL_LIMIT_PAD1_PUSH);
    EXPECT_EQ(j.rep.at_time, whole.at_time);
    EXPECT_EQ(j.rep.value, whole.value);
    EXPECT_NEAR(D(j.rep.at_time), 0.45, 0.002);
}

TEST(Preflight, a_requested_move_starts_only_when_its_check_is_through_and_not_after_the_mode_changed)
{
    Testbed s;
    ctl_ctrl_state_t st;
    ctl_ctrl_init(&st);
    st.mode = CTL_MODE_HOLD;
    ctl_traj_hold(&st.fin, N(8));  // holding with the default squeeze
    ctl_grasp_report_t rep;
    bool wrong = false;
    // 0.1 m over the default 1 s move: 1001 instants, 63 slices; nothing moves before the last
    ASSERT_TRUE(ctl_ctrl_request_move(&s.cfg, &st, N(0.1), false, false, &rep, &wrong));
    EXPECT_FALSE(ctl_ctrl_request_move(&s.cfg, &st, N(0.1), false, false, &rep, &wrong));  // one at a time
    EXPECT_TRUE(wrong);
    int cycles = 1;
    ctl_move_status_t r;
    while ((r = ctl_ctrl_continue_move(&s.cfg, &st, &rep)) == CTL_MOVE_CHECKING) {
        EXPECT_EQ(st.mode, CTL_MODE_HOLD);
        ++cycles;
    }
    EXPECT_EQ(r, CTL_MOVE_STARTED);
    EXPECT_EQ(cycles, 63);
    EXPECT_EQ(st.mode, CTL_MODE_MOVE);
    EXPECT_NEAR(D(st.traj.t_end), 1.0, 1e-9);
    // a second request, then a fault before its check is through: abandoned, the target stays
    ctl_ctrl_init(&st);
    st.mode = CTL_MODE_HOLD;
    ctl_traj_hold(&st.fin, N(8));
    ASSERT_TRUE(ctl_ctrl_request_move(&s.cfg, &st, N(0.1), false, false, &rep, &wrong));
    EXPECT_EQ(ctl_ctrl_continue_move(&s.cfg, &st, &rep), CTL_MOVE_CHECKING);
    st.mode = CTL_MODE_SAFE_HOLD;
    EXPECT_EQ(ctl_ctrl_continue_move(&s.cfg, &st, &rep), CTL_MOVE_ABANDONED);
    EXPECT_EQ(st.mode, CTL_MODE_SAFE_HOLD);
    EXPECT_EQ(D(st.traj.t_end), 0.0);
}

TEST(Preflight, the_acceleration_room_is_where_a_plans_check_starts_to_refuse)
{
    // no viscous friction: the room does not depend on the speed, so a whole move's peak acceleration can be
    // held against it. A move whose peak is 3 % under the room passes, 3 % over is refused, by the limit the
    // testbed makes the tightest (M = 0.6 kg, F_in = 8 N, defl_limit 17 mm, 31.4 N/A; equal shares keep
    // N1 + N2 = 2 F_in, clear of friction):
    //  - the defaults: spring 1, (0.017 * 800 - 8) / 0.3 = 18.7 m/s^2, before the pads' (8 - 1) / 0.3 = 23.3
    //    and the currents' (0.8 * 5 * 31.4 - 8 - 1.5) / (4.75 + 0.3) = 23.0;
    //  - all of the net force on arm 1 on stiff springs with a large current limit (and a grippier pad, for
    //    N1 + N2 then falls with the acceleration): pad 1, (8 - 1) / 0.6;
    //  - stiff springs, a 2 A limit: the current, (0.8 * 2 * 31.4 - 8 - 1.5) / 5.05 = 8.1 m/s^2
    const char *stiff = "20000";
    const struct {
        Testbed s;
        double room;
        std::vector<ctl_limit_t> limits;
    } cases[] = {
        {Testbed({{"model.viscous1", "0"}, {"model.viscous2", "0"}, {"ctl.travel_max", "1"}, {"ctl.travel_min", "-1"}}),
         (0.017 * 800 - 8) / 0.3, {CTL_LIMIT_DEFLECTION1}},
        {Testbed({{"model.viscous1", "0"}, {"model.viscous2", "0"}, {"ctl.travel_max", "1"}, {"ctl.travel_min", "-1"},
                  {"ctl.alloc", "1"}, {"model.k1", stiff}, {"model.k2", stiff}, {"model.current_limit", "100"},
                  {"model.mu", "1.5"}}),
         (8.0 - 1) / 0.6, {CTL_LIMIT_PAD1_PUSH, CTL_LIMIT_PAD2_PUSH}},
        {Testbed({{"model.viscous1", "0"}, {"model.viscous2", "0"}, {"ctl.travel_max", "1"}, {"ctl.travel_min", "-1"},
                  {"model.k1", stiff}, {"model.k2", stiff}, {"model.current_limit", "2"}}),
         (0.8 * 2 * 31.4159 - 8 - 1.5) / (kW + 0.3), {CTL_LIMIT_CURRENT1, CTL_LIMIT_CURRENT2}},
    };
    for (const auto &c : cases) {
        const num_t f_in = c.s.cfg.f_in, T = N(0.5), tr_time = N(0.125);
        ctl_traj_t tr;
        ASSERT_TRUE(ctl_traj_plan_move(&tr, N(0), N(0.01), T, tr_time));
        double a_peak = 0;
        for (int k = 0; k <= 500; ++k) {
            ctl_traj_sample_t x;
            ctl_traj_eval(&tr, N(k * 0.001), &x);
            a_peak = std::max(a_peak, std::fabs(D(x.a)));
        }
        const double room = D(ctl_accel_room(&c.s.cfg, f_in, N(0)));
        EXPECT_NEAR(room, c.room, 0.002 * c.room);
        EXPECT_NEAR(D(ctl_accel_room(&c.s.cfg, f_in, N(2))), room, 1e-6 * room);  // speed-free here
        for (const double scale : {0.97, 1.03}) {
            ASSERT_TRUE(ctl_traj_plan_move(&tr, N(0), N(0.01 * scale * room / a_peak), T, tr_time));
            ctl_grasp_report_t rep;
            const bool ok = ctl_grasp_check(&c.s.cfg, &tr, f_in, N(0), false, &rep);
            EXPECT_EQ(ok, scale < 1) << scale << " " << c.room << " limit " << rep.limit << " at " << D(rep.at_time);
            if (!ok) {
                EXPECT_NE(std::find(c.limits.begin(), c.limits.end(), rep.limit), c.limits.end()) << rep.limit << " " << D(rep.at_time);
            }
        }
    }
}
