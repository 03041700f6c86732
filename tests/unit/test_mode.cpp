// The mode machine (ctl_mode.h): each mode's properties as the docs state
// them (the enum's comments, docs/control-law.md), the requests and faults
// that follow them, and the fault reactions: a fault while holding never lets
// go of the payload.
#include <gtest/gtest.h>

#include <cmath>

#include "core_testbed.hpp"
extern "C" {
#include "ctl_mode.h"
#include "ctl_request.h"
}

namespace {

const ctl_mode_t kModes[] = {CTL_MODE_IDLE, CTL_MODE_APPROACH, CTL_MODE_GRASP,  CTL_MODE_HOLD,     CTL_MODE_MOVE,
                             CTL_MODE_INSERT, CTL_MODE_RELEASE, CTL_MODE_FAULT, CTL_MODE_SAFE_HOLD};

bool in(ctl_mode_t m, std::initializer_list<ctl_mode_t> set)
{
    for (ctl_mode_t x : set) {
        if (x == m) {
            return true;
        }
    }
    return false;
}

// a controller in mode m (its estimates at a grasp at rest)
ctl_ctrl_state_t in_mode(const Testbed &s, ctl_mode_t m)
{
    ctl_ctrl_state_t st;
    ctl_inputs_t inp = grasped_at_rest();
    ctl_outputs_t out;
    ctl_ctrl_init(&st);
    ctl_ctrl_step(&s.cfg, &st, &inp, &out);
    st.mode = m;
    return st;
}

}  // namespace

TEST(Mode, each_modes_properties_are_those_the_docs_state)
{
    using std::initializer_list;
    for (ctl_mode_t m : kModes) {
        const ctl_mode_props_t *p = ctl_mode_props(m);
        // the drives are off only in IDLE and FAULT
        EXPECT_EQ(p->drives_on, !in(m, {CTL_MODE_IDLE, CTL_MODE_FAULT})) << m;
        // the cooperative law holds the payload from GRASP to RELEASE
        EXPECT_EQ(p->holding, in(m, {CTL_MODE_GRASP, CTL_MODE_HOLD, CTL_MODE_MOVE, CTL_MODE_INSERT, CTL_MODE_RELEASE}))
            << m;
        // squeezed: those and SAFE_HOLD, which keeps the squeeze
        EXPECT_EQ(p->squeezed, p->holding || m == CTL_MODE_SAFE_HOLD) << m;
        // the axes follow a plan while approaching, grasping, moving, inserting, releasing
        EXPECT_EQ(p->follows_plan,
                  in(m, {CTL_MODE_APPROACH, CTL_MODE_GRASP, CTL_MODE_MOVE, CTL_MODE_INSERT, CTL_MODE_RELEASE}))
            << m;
        EXPECT_EQ(p->may_release, in(m, {CTL_MODE_GRASP, CTL_MODE_HOLD, CTL_MODE_INSERT, CTL_MODE_SAFE_HOLD})) << m;
        // a new squeeze ramps at once where the law holds and is not letting go
        EXPECT_EQ(p->squeeze_ramps, p->holding && m != CTL_MODE_RELEASE) << m;
        // another law only with nothing held
        EXPECT_EQ(p->law_writable, !p->drives_on) << m;
        // a fault is handled in FAULT and SAFE_HOLD
        EXPECT_EQ(p->faulted, in(m, {CTL_MODE_FAULT, CTL_MODE_SAFE_HOLD})) << m;
    }
    // a value outside the enum is taken for IDLE: nothing on, nothing held
    EXPECT_FALSE(ctl_mode_props((ctl_mode_t)42)->drives_on);
}

TEST(Mode, a_fault_goes_to_safe_hold_where_the_law_holds_else_to_fault_and_the_first_reason_stays)
{
    Testbed s;
    for (ctl_mode_t m : kModes) {
        ctl_ctrl_state_t st = in_mode(s, m);
        ctl_mode_fault(&st, CTL_FAULT_DRIVE);
        const ctl_mode_t want = ctl_mode_props(m)->faulted ? m
                                : ctl_mode_props(m)->holding ? CTL_MODE_SAFE_HOLD
                                                             : CTL_MODE_FAULT;
        EXPECT_EQ(st.mode, want) << m;
        ctl_mode_fault(&st, CTL_FAULT_PAYLOAD_LOST);
        EXPECT_EQ(st.mode, want) << m;
        EXPECT_EQ(st.fault, in(m, {CTL_MODE_FAULT, CTL_MODE_SAFE_HOLD}) ? CTL_FAULT_NONE : CTL_FAULT_DRIVE) << m;
    }
}

TEST(Mode, release_is_taken_exactly_where_the_mode_may_release_and_idle_never_where_it_is_squeezed)
{
    Testbed s;
    for (ctl_mode_t m : kModes) {
        ctl_grasp_report_t rep;
        bool wrong = false;
        ctl_ctrl_state_t st = in_mode(s, m);
        EXPECT_EQ(ctl_ctrl_request_mode(&s.cfg, &st, CTL_MODE_RELEASE, &rep, &wrong), ctl_mode_props(m)->may_release)
            << m;
        EXPECT_EQ(wrong, !ctl_mode_props(m)->may_release) << m;
        if (ctl_mode_props(m)->may_release && m != CTL_MODE_SAFE_HOLD) {
            EXPECT_EQ(st.mode, CTL_MODE_RELEASE) << m;
        }
        st = in_mode(s, m);
        EXPECT_EQ(ctl_ctrl_request_mode(&s.cfg, &st, CTL_MODE_IDLE, &rep, &wrong), !ctl_mode_props(m)->squeezed) << m;
        EXPECT_EQ(st.mode, ctl_mode_props(m)->squeezed ? m : CTL_MODE_IDLE) << m;
    }
}

TEST(Mode, a_squeeze_change_is_checked_where_the_payload_is_squeezed_and_ramps_where_the_law_holds_it)
{
    Testbed s;
    const uint32_t f_in = (uint32_t)ctl_param_find("ctl.f_in");
    for (ctl_mode_t m : kModes) {
        ctl_ctrl_state_t st = in_mode(s, m);
        ctl_grasp_report_t rep;
        // 0.5 N cannot hold the 0.5 kg payload by friction: refused only where it is squeezed
        EXPECT_EQ(ctl_ctrl_param_allowed(&s.cfg, &st, f_in, N(0.5), &rep), !ctl_mode_props(m)->squeezed) << m;
        const uint32_t before = st.n_fin;
        st.n_fin = 7;
        ctl_ctrl_param_changed(&s.cfg, &st, f_in);
        EXPECT_EQ(st.n_fin == 0, ctl_mode_props(m)->squeeze_ramps) << m << " " << before;
    }
}

TEST(Mode, missing_inputs_fault_only_where_the_drives_are_on)
{
    Testbed s;
    ctl_inputs_t inp = grasped_at_rest();
    inp.fresh_sensors = false;  // the sensor frame missing for longer than ctl.sensor_timeout (5 cycles)
    // (modes that persist on these inputs: GRASP, MOVE and RELEASE would end their plans at once)
    for (ctl_mode_t m : {CTL_MODE_IDLE, CTL_MODE_APPROACH, CTL_MODE_HOLD, CTL_MODE_INSERT, CTL_MODE_FAULT,
                         CTL_MODE_SAFE_HOLD}) {
        ctl_ctrl_state_t st = in_mode(s, m);
        ctl_outputs_t out;
        for (int k = 0; k < 20; ++k) {
            ctl_ctrl_step(&s.cfg, &st, &inp, &out);
        }
        const ctl_mode_props_t *p = ctl_mode_props(m);
        if (!p->drives_on || m == CTL_MODE_SAFE_HOLD) {
            EXPECT_EQ(st.mode, m) << m;  // nothing to fault (IDLE) or faulted already
            EXPECT_EQ(st.fault, CTL_FAULT_NONE) << m;
        } else {
            EXPECT_EQ(st.fault, CTL_FAULT_INPUT_TIMEOUT) << m;
            EXPECT_EQ(st.mode, p->holding ? CTL_MODE_SAFE_HOLD : CTL_MODE_FAULT) << m;
        }
        EXPECT_EQ(out.enable[0], ctl_mode_props(st.mode)->drives_on) << m;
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

