// The n-arm library (chapter 3, planar dynamics) against the thesis's theory;
// chapter 2 and the cooperative inverse kinematics are in test_narm_ch2.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <random>

#include "narm.hpp"
#include "narm_testing.hpp"
#include "planar.hpp"

using namespace tandem::narm;
using narm_testing::random_spd;
using narm_testing::rng;

namespace {

// A of eq. 3-26: the same rotation on the translational and rotational parts
template <int D>
Mat<D> random_A()
{
    std::uniform_real_distribution<double> u(-M_PI, M_PI);
    Mat<D> A = Mat<D>::Identity();
    if constexpr (D == 3) {
        A = planar_A(u(rng()));
    } else {
        Eigen::Matrix3d R = (Eigen::AngleAxisd(u(rng()), Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(u(rng()), Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(u(rng()), Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
        A.template block<3, 3>(0, 0) = R;
        A.template block<3, 3>(3, 3) = R;
    }
    return A;
}

// The closed loop of plant + law (states x_m, v_m, x_i, v_i) linearised by
// central differences, and its eigenvalues against the designed poles
// (roots of s^2 + K_vd s + K_pd per direction, eq. 3-40).
template <int D, int N>
double worst_pole_error(bool printed_gains)
{
    typename ElasticLaw<D, N>::Design d;
    std::uniform_real_distribution<double> pole(5, 60), arm(80, 200);
    Vec<D> kpm, kvm;
    std::vector<std::complex<double>> want;
    for (int k = 0; k < D; ++k) {
        double p1 = pole(rng()), p2 = pole(rng());  // payload: real poles -p1, -p2
        kpm(k) = p1 * p2;
        kvm(k) = p1 + p2;
        want.push_back(-p1);
        want.push_back(-p2);
    }
    d.kpmd = kpm.asDiagonal();
    d.kvmd = kvm.asDiagonal();
    for (int i = 0; i < N; ++i) {
        Vec<D> kp, kv;
        for (int k = 0; k < D; ++k) {
            double w = arm(rng()), z = 0.7;  // arms: complex pair, natural frequency w, damping 0.7
            kp(k) = w * w;
            kv(k) = 2 * z * w;
            want.push_back({-z * w, w * std::sqrt(1 - z * z)});
            want.push_back({-z * w, -w * std::sqrt(1 - z * z)});
        }
        d.kpd[i] = kp.asDiagonal();
        d.kvd[i] = kv.asDiagonal();
    }
    Mat<D> M = random_spd<D>(0.5, 3);
    std::array<Mat<D>, N> W, K, A;
    for (int i = 0; i < N; ++i) {
        W[i] = random_spd<D>(1, 10);
        K[i] = random_spd<D>(100, 5000);
        A[i] = random_A<D>();
    }
    TaskSpaceLaw<D, N> law;
    law.configure(d, M, W, K, A, printed_gains);
    constexpr int S = 2 * D * (N + 1);
    auto f = [&](const Eigen::Matrix<double, S, 1> &s) {
        Vec<D> xm = s.template segment<D>(0), vm = s.template segment<D>(D);
        std::array<Vec<D>, N> x, v, u;
        for (int i = 0; i < N; ++i) {
            x[i] = s.template segment<D>(2 * D * (i + 1));
            v[i] = s.template segment<D>(2 * D * (i + 1) + D);
        }
        law.step(Vec<D>::Zero(), xm, vm, x, v, u);
        Eigen::Matrix<double, S, 1> ds;
        Vec<D> Fs = Vec<D>::Zero();
        for (int i = 0; i < N; ++i) {
            Vec<D> Fi = A[i] * K[i] * A[i].transpose() * (x[i] - xm);  // on the payload
            Fs += Fi;
            ds.template segment<D>(2 * D * (i + 1)) = v[i];
            ds.template segment<D>(2 * D * (i + 1) + D) = W[i].inverse() * (u[i] - Fi);
        }
        ds.template segment<D>(0) = vm;
        ds.template segment<D>(D) = M.inverse() * Fs;
        return ds;
    };
    Eigen::Matrix<double, S, S> Jac;
    for (int j = 0; j < S; ++j) {
        Eigen::Matrix<double, S, 1> a = Eigen::Matrix<double, S, 1>::Zero(), b = a;
        a(j) = 1e-3;
        b(j) = -1e-3;
        Jac.col(j) = (f(a) - f(b)) / 2e-3;  // exact for a linear loop
    }
    Eigen::EigenSolver<Eigen::Matrix<double, S, S>> es(Jac);
    std::vector<std::complex<double>> got(es.eigenvalues().data(), es.eigenvalues().data() + S);
    double worst = 0;
    for (auto w : want) {  // nearest eigenvalue for each designed pole, each used once
        auto it = std::min_element(got.begin(), got.end(),
                                   [&](auto p, auto q) { return std::abs(p - w) < std::abs(q - w); });
        worst = std::max(worst, std::abs(*it - w) / std::abs(w));
        got.erase(it);
    }
    return worst;
}

}  // namespace

TEST(NArm, closed_loop_poles_equal_the_designed_poles_two_arms_planar)
{
    EXPECT_LT((worst_pole_error<3, 2>(false)), 1e-6);
}
TEST(NArm, closed_loop_poles_equal_the_designed_poles_three_arms_planar)
{
    EXPECT_LT((worst_pole_error<3, 3>(false)), 1e-6);
}
TEST(NArm, closed_loop_poles_equal_the_designed_poles_two_arms_spatial)
{
    EXPECT_LT((worst_pole_error<6, 2>(false)), 1e-6);
}
TEST(NArm, closed_loop_poles_equal_the_designed_poles_three_arms_spatial)
{
    EXPECT_LT((worst_pole_error<6, 3>(false)), 1e-6);
}
TEST(NArm, gains_as_printed_in_3_41_misplace_the_poles)
{
    // erratum: with K_pi = W K_pid - A^-1 K A the arms' poles move as soon as A
    // does not commute with K
    EXPECT_GT((worst_pole_error<6, 2>(true)), 1e-3);
}

TEST(NArm, error_system_of_3_39_has_the_designed_poles)
{
    typename ElasticLaw<3, 2>::Design d;
    d.kpmd = Eigen::Vector3d(4e3, 2e3, 1e3).asDiagonal();  // Table 3.3
    d.kvmd = Eigen::Vector3d(130, 90, 65).asDiagonal();
    d.kpd[0] = d.kpd[1] = Mat<3>::Identity() * 1e4;
    d.kvd[0] = d.kvd[1] = Mat<3>::Identity() * 200;
    Mat<3> M = Eigen::Vector3d(1, 1, 1.3e-3).asDiagonal();
    std::array<Mat<3>, 2> W = {random_spd<3>(0.5, 2), random_spd<3>(0.5, 2)};
    std::array<Mat<3>, 2> K = {Mat<3>(Eigen::Vector3d(1e3, 2e3, 2).asDiagonal()), Mat<3>(Eigen::Vector3d(1e3, 2e3, 2).asDiagonal())};
    std::array<Mat<3>, 2> A = {planar_A(0.3), planar_A(0.3)};
    auto g = ElasticLaw<3, 2>::gains(d, M, W, K, A);
    auto E = ElasticLaw<3, 2>::error_system(g, M, W, K, A);
    Eigen::EigenSolver<decltype(E)> es(E);
    std::vector<double> re;
    for (int i = 0; i < E.rows(); ++i) {
        EXPECT_NEAR(es.eigenvalues()(i).imag(), 0, 1e-3 * 100);  // repeated roots split by ~sqrt(eps)
        re.push_back(es.eigenvalues()(i).real());
    }
    std::sort(re.begin(), re.end());
    // the roots of 3.7.3 (-50 -80, -40 -50, -25 -40) and the arms' double -100
    std::vector<double> want = {-100, -100, -100, -100, -100, -100, -100, -100, -100, -100, -100, -100,
                                -80, -50, -50, -40, -40, -25};
    for (size_t i = 0; i < want.size(); ++i) {
        EXPECT_NEAR(re[i], want[i], 2e-3 * std::fabs(want[i])) << i;  // double roots split ~sqrt(eps)
    }
}

TEST(Planar, inertia_matches_the_lagrangian_with_the_corrected_term_of_3_7_1)
{
    // l1 != l2 so that the printed "2 l1 g3 c3" and the right 2 l2 g3 c3 differ
    std::vector<PlanarLink> L = {{0.4, 0.2, 0.3, 1e-3}, {0.25, 0.1, 0.2, 5e-4}, {0.1, 0.05, 0.1, 1e-4}};
    PlanarArm a(L, {0, 0}, 0);
    Eigen::VectorXd q(3);
    q << 0.3, -0.7, 1.1;
    const double m1 = 0.3, m2 = 0.2, m3 = 0.1, l1 = 0.4, l2 = 0.25, g1 = 0.2, g2 = 0.1, g3 = 0.05;
    const double I1 = 1e-3, I2 = 5e-4, I3 = 1e-4;
    const double c2 = std::cos(q(1)), c3 = std::cos(q(2)), c23 = std::cos(q(1) + q(2));
    const double H11 = m1 * g1 * g1 + m2 * (l1 * l1 + g2 * g2 + 2 * l1 * g2 * c2) +
                       m3 * (l1 * l1 + l2 * l2 + g3 * g3 + 2 * l1 * l2 * c2 + 2 * l1 * g3 * c23 + 2 * l2 * g3 * c3) +
                       (I1 + I2 + I3);
    const double H11_printed = H11 - m3 * 2 * l2 * g3 * c3 + m3 * 2 * l1 * g3 * c3;
    const double H22 = m2 * g2 * g2 + m3 * (l2 * l2 + g3 * g3 + 2 * l2 * g3 * c3) + (I2 + I3);
    const double H33 = m3 * g3 * g3 + I3;
    const double H23 = m3 * (g3 * g3 + l2 * g3 * c3) + I3;
    const double H13 = m3 * (g3 * g3 + l1 * g3 * c23 + l2 * g3 * c3) + I3;
    Eigen::MatrixXd H = a.inertia(q);
    EXPECT_NEAR(H(0, 0), H11, 1e-12);
    EXPECT_GT(std::fabs(H(0, 0) - H11_printed), 1e-4);
    EXPECT_NEAR(H(1, 1), H22, 1e-12);
    EXPECT_NEAR(H(2, 2), H33, 1e-12);
    EXPECT_NEAR(H(1, 2), H23, 1e-12);
    EXPECT_NEAR(H(0, 2), H13, 1e-12);
    EXPECT_LT((H - H.transpose()).norm(), 1e-14);
}

TEST(Planar, derived_coriolis_is_passive_hdot_minus_2c_skew)
{
    std::vector<PlanarLink> L = {{0.3, 0.15, 0.1, 7.5e-4}, {0.3, 0.15, 0.1, 7.5e-4}, {0.05, 0.025, 0.05, 1e-5}};
    PlanarArm a(L, {0, 0}, 0);
    Eigen::VectorXd q(3), dq(3);
    q << 2.3, -1.4, -0.8;
    dq << 0.7, -1.3, 2.1;
    Eigen::MatrixXd Hdot = Eigen::MatrixXd::Zero(3, 3);
    for (int k = 0; k < 3; ++k) {
        Hdot += a.inertia_derivative(q, k) * dq(k);
    }
    // the derivative is right (central differences)
    Eigen::MatrixXd num = (a.inertia(q + 1e-6 * dq) - a.inertia(q - 1e-6 * dq)) / 2e-6;
    EXPECT_LT((num - Hdot).norm(), 1e-8);
    Eigen::MatrixXd N = Hdot - 2 * a.coriolis(q, dq);
    EXPECT_LT((N + N.transpose()).norm(), 1e-12);
}

TEST(Chapter3, orientation_update_integrates_a_constant_rate_and_stays_orthonormal)
{
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    Eigen::Vector3d w(0.3, -0.2, 0.5);
    for (int k = 0; k < 10000; ++k) {
        T = orientation_update(T, w, 1e-4); /* eq. 3-5 */
    }
    Eigen::Matrix3d R = T.block<3, 3>(0, 0);
    Eigen::Matrix3d want = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
    EXPECT_LT((R - want).norm(), 1e-4);
    EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-12);
}

TEST(Chapter3, newton_euler_force_and_pseudo_inverse_allocation)
{
    Vec<6> acc = Vec<6>::Zero();
    Vec<6> F = newton_euler_force(2.0, Eigen::Vector3d(0.1, 0.2, 0.3), Eigen::Matrix3d::Identity(),
                                  Eigen::Vector3d(0, 0, 1.0), acc); /* eq. 3-8 */
    EXPECT_NEAR(F(2), 2.0 * 9.81, 1e-12);       // holds the weight
    EXPECT_NEAR(F.tail<3>().norm(), 0, 1e-12);  // spinning about a principal axis needs no moment
    // eq. 3-9/3-10: the allocated forces sum to the object's force; z adds only internal force
    std::vector<MatX> J = {MatX::Identity(6, 6), MatX::Identity(6, 6)};
    VecX Fo = VecX(F), z = VecX::Random(12);
    VecX f = allocate_pinv(J, Fo, z);
    EXPECT_LT((f.head(6) + f.tail(6) - Fo).norm(), 1e-12);
    VecX f0 = allocate_pinv(J, Fo, VecX::Zero(12));
    EXPECT_LT((f0.head(6) - f0.tail(6)).norm(), 1e-12);  // minimum norm: half each
}

TEST(Chapter3, split_allocation_keeps_the_sum_and_gives_each_arm_its_component)
{
    // 3.4.2, example 1: a big robot carries all feedforward and gravity, the
    // small one only the feedback outside the gravity direction (eq. 3-13)
    Vec<3> ff(0.5, -1.0, 9.81), fb(0.2, 0.1, -0.3);
    Mat<3> Pg = Vec<3>(0, 0, 1).asDiagonal(), I = Mat<3>::Identity();
    std::vector<Mat<3>> Sff = {I, Mat<3>::Zero()}, Sfb = {Pg, I - Pg};
    std::vector<Vec<3>> fin = {Vec<3>(1, 0, 0), Vec<3>(-1, 0, 0)};
    auto f = allocate_split<3>(ff, fb, Sff, Sfb, fin);
    EXPECT_LT((f[0] + f[1] - ff - fb).norm(), 1e-12);
    EXPECT_NEAR(f[1](2), 0, 1e-12);                  // nothing along gravity for the small robot
    EXPECT_NEAR(f[1](0), fb(0) - 1.0, 1e-12);        // its feedback share plus its internal force
}

TEST(Chapter3, rigid_arm_gains_of_3_24_give_the_designed_error_dynamics)
{
    // 3.5: (M + sum W_i) e'' + K_vm e' + K_pm e = 0 with K_pm = W K_pmd, K_vm = W K_vmd
    // gives e'' + K_vmd e' + K_pmd e = 0. (Eq. 3-23 prints "e'' - K_vmd e' + ...":
    // a sign slip; 3-24 and the text need the plus.)
    Mat<3> M = random_spd<3>(0.5, 2), kpmd = Vec<3>(400, 900, 100).asDiagonal(), kvmd = Vec<3>(40, 60, 20).asDiagonal();
    std::vector<Mat<3>> Wa = {random_spd<3>(1, 3), random_spd<3>(1, 3)};
    auto g = rigid_gains<3>(M, Wa, kpmd, kvmd);
    Mat<3> W = M + Wa[0] + Wa[1];
    EXPECT_LT((W.inverse() * g.kpm - kpmd).norm(), 1e-9);
    EXPECT_LT((W.inverse() * g.kvm - kvmd).norm(), 1e-9);
}
