// The laws the thesis compares with its own (ctl_laws.c, docs/laws.md), each
// against what its literature says it is: the rigid law's gains by eq. 3-24,
// the virtual target's offset inside the payload, the leader/follower's
// roles, the 3.4.2 follower as the allocation at its extreme; and which model
// values each law reads (the compare table's "from calibration" column).
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "coop_testbed.hpp"
#include "num_ref.hpp"
extern "C" {
#include "ctl_coop.h"
}

namespace {

static ctl_coop_config_t config(ctl_law_t law) { return coop_testbed(law); }

// a grasped payload in motion, away from every target
ctl_coop_in_t moving()
{
    ctl_coop_in_t in{};
    in.target = {N(0.0102), N(0.11), N(0.9), N(3.0), N(-20.0)};
    in.f_in = {N(8.0), N(0.4), N(-2.0), N(0), N(0)};
    in.xm = N(0.0101);
    in.vm = N(0.1);
    in.am = N(0.8);
    in.x[0] = N(0.0101 + 0.0098);
    in.x[1] = N(0.0101 - 0.0069);
    in.v[0] = N(0.105);
    in.v[1] = N(0.097);
    in.a[0] = N(0.7);
    in.a[1] = N(0.85);
    return in;
}

ctl_coop_out_t step(const ctl_coop_config_t &c, const ctl_coop_in_t &in)
{
    ctl_coop_out_t o{};
    ctl_law_step(&c, &in, &o);
    return o;
}

}  // namespace

TEST(Laws, rigid_payload_gains_count_every_mass_that_moves_with_it_eq_3_24)
{
    const ctl_coop_config_t c = config(CTL_LAW_RIGID);
    EXPECT_NEAR(D(c.kpm_rigid), (0.6 + 2 * 4.7479) * 900, 0.01);
    EXPECT_NEAR(D(c.kvm_rigid), (0.6 + 2 * 4.7479) * 60, 0.001);
}

TEST(Laws, rigid_hand_targets_are_the_payload_target_and_the_command_its_share_of_eq_3_15)
{
    const ctl_coop_config_t c = config(CTL_LAW_RIGID);
    const ctl_coop_in_t in = moving();
    const ctl_coop_out_t o = step(c, in);
    const double Wt = 0.6 + 2 * 4.7479;
    const double fmd = 0.6 * 0.9 + Wt * 900 * (0.0102 - 0.0101) + Wt * 60 * (0.11 - 0.1); /* eq. 3-15 */
    EXPECT_NEAR(D(o.fmd), fmd, 1e-4);
    for (int i = 0; i < 2; ++i) {
        EXPECT_NEAR(D(o.xd[i]), 0.0102, 1e-9);
        const double fd = 0.5 * fmd + (i == 0 ? 8.0 : -8.0);
        EXPECT_NEAR(D(o.u[i]), 4.7479 * 0.9 + fd, 1e-4); /* eq. 3-14 on a linear axis */
    }
}

TEST(Laws, virtual_target_lies_inside_the_payload_by_the_spring_in_series_with_the_servo)
{
    const ctl_coop_config_t c = config(CTL_LAW_VIRTUAL_TARGET);
    const ctl_coop_in_t in = moving();
    const ctl_coop_out_t o = step(c, in);
    for (int i = 0; i < 2; ++i) {
        const double k = i == 0 ? 800 : 1200, ks = 4.7479e4 - k, s = i == 0 ? 1 : -1;
        EXPECT_NEAR(D(o.xd[i]) - 0.0102, s * 8.0 * (1 / k + 1 / ks), 1e-8); // 0.01 um: Q32.32 of 1/k
        // a PD and nothing else: no feedforward of the payload's dynamics
        const double e = D(o.xd[i]) - D(in.x[i]), de = D(o.vd[i]) - D(in.v[i]);
        EXPECT_NEAR(D(o.u[i]), ks * e + 4.7479 * 200 * de, 1e-3);
    }
}

TEST(Laws, leader_positions_follower_forces_and_kim_adds_the_internal_force_to_the_leader_alone)
{
    const ctl_coop_in_t in = moving();
    const ctl_coop_out_t plain = step(config(CTL_LAW_LEADER_FOLLOWER), in);
    const ctl_coop_out_t kim = step(config(CTL_LAW_LEADER_FOLLOWER_KIM), in);
    EXPECT_NEAR(D(plain.xd[0]), 0.0102 + 8.0 / 800, 1e-9);  // the leader: the payload's target plus its deflection
    EXPECT_NEAR(D(plain.xd[1]), 0.0101 - 8.0 / 1200, 1e-9); // the follower: the payload as it is, pushed by F_in
    EXPECT_NEAR(D(kim.u[0]) - D(plain.u[0]), 8.0, 1e-6);
    EXPECT_NEAR(D(kim.u[1]), D(plain.u[1]), 1e-9);
    // the follower's command carries its force target as a feedforward
    const double e = D(plain.xd[1]) - D(in.x[1]), de = D(plain.vd[1]) - D(in.v[1]);
    EXPECT_NEAR(D(plain.u[1]), (4.7479e4 - 1200) * e + 4.7479 * 200 * de - 8.0, 1e-3);
}

TEST(Laws, follower_on_the_trajectory_is_the_elastic_law_with_all_of_the_net_force_on_arm_1)
{
    ctl_coop_config_t e = config(CTL_LAW_ELASTIC);
    e.alpha_ff = e.alpha_fb = N(1);
    ctl_coop_derive(&e);
    const ctl_coop_config_t t = config(CTL_LAW_LEADER_FOLLOWER_TRAJ);
    const ctl_coop_in_t in = moving();
    const ctl_coop_out_t a = step(e, in), b = step(t, in);
    for (int i = 0; i < 2; ++i) {
        EXPECT_EQ(a.u[i], b.u[i]);
        EXPECT_EQ(a.xd[i], b.xd[i]);
    }
    EXPECT_NEAR(D(b.fd[1]), -8.0, 1e-9); // the follower only squeezes
}

// Which model values each law reads: a 10 % change of one it does not list
// leaves its command as it was, one it lists changes it. The same lists are
// the "model values from calibration" of ./tandem compare (tandem_tools.compare).
TEST(Laws, each_law_reads_the_model_values_it_lists_and_no_other)
{
    struct Case {
        ctl_law_t law;
        std::string needs;
    };
    const std::vector<Case> cases = {
        {CTL_LAW_ELASTIC, "M W1 W2 k1 k2 c1 c2"},
        {CTL_LAW_RIGID, "M W1 W2"},
        {CTL_LAW_VIRTUAL_TARGET, "W1 W2 k1 k2"},
        {CTL_LAW_LEADER_FOLLOWER, "W1 W2 k1 k2"},
        {CTL_LAW_LEADER_FOLLOWER_KIM, "W1 W2 k1 k2"},
        {CTL_LAW_LEADER_FOLLOWER_TRAJ, "M W1 W2 k1 k2 c1 c2"},
    };
    const char *names[] = {"M", "W1", "W2", "k1", "k2", "c1", "c2"};
    const ctl_coop_in_t in = moving();
    for (const Case &cs : cases) {
        const ctl_coop_out_t base = step(config(cs.law), in);
        for (int p = 0; p < 7; ++p) {
            ctl_coop_config_t c = config(cs.law);
            num_t *v[] = {&c.M, &c.W[0], &c.W[1], &c.k[0], &c.k[1], &c.c[0], &c.c[1]};
            *v[p] = N(D(*v[p]) * 1.1);
            ctl_law_derive(&c);
            const ctl_coop_out_t o = step(c, in);
            const bool changed = o.u[0] != base.u[0] || o.u[1] != base.u[1];
            const bool listed = (" " + cs.needs + " ").find(std::string(" ") + names[p] + " ") != std::string::npos;
            EXPECT_EQ(changed, listed) << "law " << cs.law << ", model value " << names[p];
        }
    }
}
