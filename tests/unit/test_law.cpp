// The cooperative law (thesis 3.6 in one dimension) against its own theory:
// gains by eq. 3-41, and on an ideal plant (exact states, no delay, no noise)
// the error system of eq. 3-39 with the designed poles of eq. 3-40.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "coop_testbed.hpp"
#include "num_ref.hpp"
#include "response.hpp"
extern "C" {
#include "ctl_coop.h"
#include "ctl_ctrl.h"
#include "ctl_observer.h"
}

static ctl_coop_config_t testbed_config() { return coop_testbed(); }

TEST(Law, gains_follow_eq_3_41)
{
    ctl_coop_config_t c = testbed_config();
    EXPECT_NEAR(D(c.kpm), 0.6 * 900, 1e-3);
    EXPECT_NEAR(D(c.kvm), 0.6 * 60, 1e-4);
    EXPECT_NEAR(D(c.kp[0]), 4.7479 * 1e4 - 800, 0.05);
    EXPECT_NEAR(D(c.kp[1]), 4.7479 * 1e4 - 1200, 0.05);
    EXPECT_NEAR(D(c.kv[0]), 4.7479 * 200, 1e-3);
}

TEST(Law, allocation_never_changes_the_net_force_only_who_carries_it)
{
    ctl_coop_config_t c = testbed_config();
    ctl_coop_in_t in{};
    in.target.x = N(0.001);
    in.target.a = N(1.0);
    in.f_in.x = N(8);
    in.x[0] = N(8.0 / 800);
    in.x[1] = N(-8.0 / 1200);
    ctl_coop_out_t o1, o2;
    ctl_coop_step(&c, &in, &o1);
    c.alpha_ff = N(0.8);
    c.alpha_fb = N(0.1);
    ctl_coop_step(&c, &in, &o2);
    const double fmd = 0.6 * 1.0 + 540 * 0.001;
    EXPECT_NEAR(D(o1.fd[0]) + D(o1.fd[1]), fmd, 1e-4);
    EXPECT_NEAR(D(o2.fd[0]) + D(o2.fd[1]), fmd, 1e-4);
    EXPECT_NEAR(D(o2.fd[0]), 0.8 * 0.6 + 0.1 * 0.54 + 8, 1e-4);
}

// Ideal plant: W x_i'' = u_i - F_i, M x_m'' = F_1 + F_2 (+ F_ext), F_i = k_i (x_i - x_m) + c_i (v_i - v_m).
// The law's errors against the designed error system of eq. 3-39/3-40 from the same initial errors:
// the worst departure of the arms' and of the payload's, each over its own peak. The law runs every
// law_every steps of 20 us (50: sampled at 1 kHz), its command held in between.
struct Departure {
    double arm, payload;
};
static Departure departure_on_an_ideal_plant(const ctl_coop_config_t &c, const double cv[2], int law_every = 1)
{
    const double W = 4.7479, M = 0.6, k[2] = {800, 1200};
    double xm = 0.001, vm = 0, am = 0, x[2] = {xm + 8.0 / 800, xm - 8.0 / 1200}, v[2] = {0, 0}, a[2] = {0, 0};
    const double h = 2e-5;
    const int per_ms = 50;
    std::vector<double> em, e1, e2;  // the law's errors every millisecond
    tandem::theory::ErrorState x0;
    ctl_coop_out_t o;
    for (int n = 0; n < 15000; ++n) {
        if (n % law_every == 0) {  // the command held between the law's samples
            ctl_coop_in_t in{};
            in.f_in.x = N(8);
            in.xm = N(xm);
            in.vm = N(vm);
            in.am = N(am);
            for (int i = 0; i < 2; ++i) {
                in.x[i] = N(x[i]);
                in.v[i] = N(v[i]);
                in.a[i] = N(a[i]);
            }
            ctl_coop_step(&c, &in, &o);
        }
        if (n == 0) {
            auto one = [](double val) { return Eigen::VectorXd::Constant(1, val); };
            x0 = {one(D(o.em)), one(D(o.dem)), {one(D(o.e[0])), one(D(o.e[1]))}, {one(D(o.de[0])), one(D(o.de[1]))}};
        }
        if (n % per_ms == 0) {
            em.push_back(D(o.em));
            e1.push_back(D(o.e[0]));
            e2.push_back(D(o.e[1]));
        }
        double F[2];
        for (int i = 0; i < 2; ++i) {
            F[i] = k[i] * (x[i] - xm) + cv[i] * (v[i] - vm);
        }
        am = (F[0] + F[1]) / M;
        for (int i = 0; i < 2; ++i) {
            a[i] = (D(o.u[i]) - F[i]) / W;
            v[i] += h * a[i];
            x[i] += h * v[i];
        }
        vm += h * am;
        xm += h * vm;
    }
    const auto sys = tandem::theory::linear_axis(0.6, D(c.kpmd), D(c.kvmd), {D(c.kpd[0]), D(c.kpd[1])},
                                                 {D(c.kvd[0]), D(c.kvd[1])}, {800, 1200});
    const auto des = tandem::theory::simulate(sys, x0, per_ms * h, (int)em.size(), {}, per_ms);
    const auto des_m = tandem::theory::component(des, -1, 0), des_1 = tandem::theory::component(des, 0, 0),
               des_2 = tandem::theory::component(des, 1, 0);
    double worst_arm = 0, worst_pay = 0, peak_arm = 0, peak_pay = 0;
    for (size_t n = 1; n < em.size(); ++n) {
        worst_arm = std::max({worst_arm, std::fabs(e1[n] - des_1[n]), std::fabs(e2[n] - des_2[n])});
        worst_pay = std::max(worst_pay, std::fabs(em[n] - des_m[n]));
        peak_arm = std::max({peak_arm, std::fabs(des_1[n]), std::fabs(des_2[n])});
        peak_pay = std::max(peak_pay, std::fabs(des_m[n]));
    }
    EXPECT_GT(peak_arm, 1e-4);
    return {worst_arm / peak_arm, worst_pay / peak_pay};
}

TEST(Law, on_an_ideal_plant_the_errors_follow_the_designed_poles)
{
    const double cv[2] = {2, 2};
    const Departure d = departure_on_an_ideal_plant(testbed_config(), cv);
    // the law leaves out c_i x'''_i / k_i (arm jerk): a few per cent at most
    EXPECT_LT(d.arm, 0.03);
    EXPECT_LT(d.payload, 0.03);
}

// Springs beyond the pre-flight's gate REFUSED_SPRING_TOO_VISCOUS (c/k times the arm's pole at most
// 1.5): 13 and 20 N s/m on 800 and 1200 N/m, arms at 200 rad/s (c_1/k_1 x pole = 3.3 and 5), payload at
// 80, the law sampled at 1 kHz on exact states. The viscous term's design-taken acceleration and jerk
// (ctl_coop_step) still leave the payload on its designed response: on an ideal loop the springs'
// damping sets no limit (docs/control-law.md, "The viscous gate").
TEST(Law, on_an_ideal_sampled_loop_viscous_springs_leave_the_payload_on_its_designed_poles)
{
    for (const double cc : {13.0, 20.0}) {
        const double cv[2] = {cc, cc};
        ctl_coop_config_t c = testbed_config();
        for (int i = 0; i < 2; ++i) {
            c.c[i] = N(cc);
            c.kpd[i] = N(4e4);
            c.kvd[i] = N(400);
        }
        c.kpmd = N(80.0 * 80);
        c.kvmd = N(160);
        ctl_law_derive(&c);
        EXPECT_LT(departure_on_an_ideal_plant(c, cv, 50).payload, 0.03) << "c " << cc;
    }
}

TEST(Observer, estimates_velocity_and_an_unknown_constant_force)
{
    ctl_obs_config_t cfg;
    ctl_obs_configure(&cfg, N(250), N(0.001));
    ctl_obs_state_t st;
    ctl_obs_reset(&st, N(0));
    // a body pushed by a known 1 m/s^2 and an unknown 0.5 m/s^2
    double x = 0, vel = 0;
    for (int n = 0; n < 400; ++n) {
        ctl_obs_step(&cfg, &st, N(x), N(1.0));
        x += vel * 0.001 + 0.5 * 1.5 * 1e-6;
        vel += 1.5 * 0.001;
    }
    EXPECT_NEAR(D(st.w), 0.5, 1e-3);
    EXPECT_NEAR(D(st.v), vel, 1e-4);
    EXPECT_NEAR(D(st.x), x, 1e-7);
}
