// The pre-flight check and the fault reactions: what cannot be done is
// refused before anything moves, naming the limit, the shortfall and when;
// a fault while holding never lets go of the payload. Expected values from
// the testbed's physics (docs/control-law.md), not from the code.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "num_ref.hpp"
extern "C" {
#include "ctl_ctrl.h"
}

namespace {

// parameters at the schema's defaults with the given "name", value pairs written
struct Testbed {
    ctl_params_t p;
    ctl_ctrl_config_t cfg;
    explicit Testbed(std::initializer_list<std::pair<const char *, const char *>> sets = {})
    {
        ctl_params_defaults(&p);
        for (const auto &kv : sets) {
            const int32_t i = ctl_param_find(kv.first);
            EXPECT_GE(i, 0) << kv.first;
            // the value as decimal mantissa and exponent
            const std::string v = kv.second;
            const auto e = v.find('e');
            const std::string m = e == std::string::npos ? v : v.substr(0, e);
            int exp10 = e == std::string::npos ? 0 : std::stoi(v.substr(e + 1));
            std::string digits;
            for (size_t k = 0; k < m.size(); ++k) {
                if (m[k] == '.') {
                    exp10 -= (int)(m.size() - k - 1);
                } else {
                    digits += m[k];
                }
            }
            EXPECT_EQ(ctl_params_write(&p, (uint32_t)i, std::stoi(digits), (int8_t)exp10), CTL_PARAM_OK) << kv.first;
        }
        ctl_ctrl_configure(&p, N(0.001), &cfg);
    }
};

constexpr double kW = 4.7479, kM = 0.6, kFpa = 31.4159;  // W, M, force per amp of the default testbed

}  // namespace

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

// the inputs of a grasp at rest: hands at +-(width/2) beyond zero deflection, springs at F_in = 8 N
ctl_inputs_t grasped_at_rest()
{
    ctl_inputs_t in{};
    in.fresh_drive[0] = in.fresh_drive[1] = in.fresh_sensors = in.payload_present = true;
    in.defl[0] = N(8.0 / 800);
    in.defl[1] = N(-8.0 / 1200);
    in.enc[0] = 4096;
    in.enc[1] = -2731;
    return in;
}

// a fresh controller put in HOLD on those inputs and stepped 300 cycles
void hold_for_300_cycles(const Testbed &s, ctl_ctrl_state_t &st, const ctl_inputs_t &in, ctl_outputs_t &out)
{
    ctl_ctrl_init(&st);
    ctl_ctrl_step(&s.cfg, &st, &in, &out);
    st.mode = CTL_MODE_HOLD;
    for (int k = 0; k < 300; ++k) {
        ctl_ctrl_step(&s.cfg, &st, &in, &out);
    }
}

TEST(SafeHold, a_fault_while_holding_keeps_both_axes_where_they_are_until_released)
{
    // the inputs below stand still whatever the controller commands (no plant here):
    // without the disturbance observer's compensation the commands are then the law's own
    Testbed s({{"ctl.dob", "0"}, {"ctl.friction_comp", "0"}});
    ctl_ctrl_state_t st;
    ctl_inputs_t in = grasped_at_rest();
    ctl_outputs_t out;
    hold_for_300_cycles(s, st, in, out);
    const double x1 = D(st.obs_arm[0].x), x2 = D(st.obs_arm[1].x);
    // a deflection past ctl.fault_defl while holding: SAFE_HOLD, not FAULT, drives on
    in.defl[0] = N(0.019);
    ctl_ctrl_step(&s.cfg, &st, &in, &out);
    EXPECT_EQ(st.mode, CTL_MODE_SAFE_HOLD);
    EXPECT_EQ(st.fault, CTL_FAULT_DEFLECTION);
    EXPECT_TRUE(out.enable[0] && out.enable[1]);
    EXPECT_NEAR(D(st.x_hold[0]), x1, 1e-6);
    EXPECT_NEAR(D(st.x_hold[1]), x2, 1e-6);
    // holding at rest, each axis pushes against its spring's force: F = k d (+ no PD error)
    in.defl[0] = N(8.0 / 800);
    for (int k = 0; k < 300; ++k) {
        ctl_ctrl_step(&s.cfg, &st, &in, &out);
    }
    EXPECT_NEAR(D(out.current[0]) * kFpa, 8.0, 0.5);
    EXPECT_NEAR(D(out.current[1]) * kFpa, -8.0, 0.5);
    // the sensors fall silent: still held, on the encoders and the last spring forces
    in.fresh_sensors = false;
    for (int k = 0; k < 20; ++k) {
        ctl_ctrl_step(&s.cfg, &st, &in, &out);
    }
    EXPECT_EQ(st.mode, CTL_MODE_SAFE_HOLD);
    EXPECT_TRUE(out.enable[0] && out.enable[1]);
    EXPECT_NEAR(D(out.current[0]) * kFpa, 8.0, 0.5);
    // IDLE would drop the payload: refused; RELEASE backs off, then IDLE
    ctl_grasp_report_t rep;
    bool wrong = false;
    EXPECT_FALSE(ctl_ctrl_request_mode(&s.cfg, &st, CTL_MODE_IDLE, &rep, &wrong));
    EXPECT_TRUE(wrong);
    in.fresh_sensors = true;
    EXPECT_TRUE(ctl_ctrl_request_mode(&s.cfg, &st, CTL_MODE_RELEASE, &rep, &wrong));
    for (int k = 0; k < 2000 && st.mode == CTL_MODE_SAFE_HOLD; ++k) {
        ctl_ctrl_step(&s.cfg, &st, &in, &out);
    }
    EXPECT_EQ(st.mode, CTL_MODE_IDLE);
    EXPECT_LT(D(st.x_hold[0]), x1 - 0.01); /* backed off by the spring's 10 mm and more */
    EXPECT_GT(D(st.x_hold[1]), x2 + 0.0066);
}

#if !CTL_FIXED
TEST(SafeHold, a_non_finite_command_gives_no_current_and_a_numeric_fault_then_the_payload_is_held)
{
    // the float build only: the fixed build saturates and has no NaN. Before, clamping turned a NaN
    // command into the negative rail (full reverse) with the saturation flag false.
    // (no plant here: the inputs stand still, so no disturbance compensation, as above)
    Testbed s({{"ctl.dob", "0"}, {"ctl.friction_comp", "0"}});
    ctl_ctrl_state_t st;
    const ctl_inputs_t in = grasped_at_rest();
    ctl_outputs_t out;
    for (const num_t bad : {(num_t)NAN, (num_t)INFINITY, (num_t)-INFINITY}) {
        hold_for_300_cycles(s, st, in, out);
        st.obs_arm[0].x = bad;  // an arm's estimate gone bad: the law's command follows it
        ctl_ctrl_step(&s.cfg, &st, &in, &out);
        EXPECT_EQ(D(out.current[0]), 0.0) << bad;
        EXPECT_EQ(st.fault, CTL_FAULT_NUMERIC);
        EXPECT_EQ(st.mode, CTL_MODE_SAFE_HOLD);
        // the estimates start over from the measurements: the hold is where the encoders are, and it pushes
        // against the spring again (F = k d = 8 N on axis 1)
        for (int k = 0; k < 300; ++k) {
            ctl_ctrl_step(&s.cfg, &st, &in, &out);
        }
        EXPECT_EQ(st.mode, CTL_MODE_SAFE_HOLD);
        EXPECT_TRUE(std::isfinite(D(out.current[0])) && out.enable[0]);
        EXPECT_NEAR(D(out.current[0]) * kFpa, 8.0, 0.5) << bad;
        EXPECT_NEAR(D(st.x_hold[0]), 4096 * 2.44140625e-6, 1e-9);
    }
}
#endif

TEST(SafeHold, a_fault_with_no_payload_held_turns_the_drives_off)
{
    Testbed s;
    ctl_ctrl_state_t st;
    ctl_ctrl_init(&st);
    ctl_inputs_t in{};
    in.fresh_drive[0] = in.fresh_drive[1] = in.fresh_sensors = in.payload_present = true;
    in.drive_timeout[0] = true;
    ctl_outputs_t out;
    ctl_ctrl_step(&s.cfg, &st, &in, &out);
    st.mode = CTL_MODE_APPROACH;
    ctl_ctrl_step(&s.cfg, &st, &in, &out);
    EXPECT_EQ(st.mode, CTL_MODE_FAULT);
    EXPECT_EQ(st.fault, CTL_FAULT_DRIVE);
    EXPECT_FALSE(out.enable[0] || out.enable[1]);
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
