// The n-arm library's chapter 2 (stiffness split, projections, closed-loop
// DOF, object mobility, the examples of 2.3.6) and the cooperative inverse
// kinematics of 2.4, against the thesis's theory.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "narm.hpp"
#include "narm_testing.hpp"
#include "planar.hpp"

using namespace tandem::narm;
using narm_testing::random_spd;

TEST(Chapter2, projections_satisfy_their_identities_and_the_split_is_by_reach)
{
    Eigen::MatrixXd K = random_spd<6>(1e2, 1e6);
    Eigen::MatrixXd G = Eigen::MatrixXd::Identity(6, 6);  // forces act directly
    Eigen::VectorXd lim = Eigen::VectorXd::Constant(6, 10.0);
    Split s = split_stiffness(K, G, lim, 1e-3);  // elastic where 10 N deflect >= 1 mm, i.e. lambda <= 1e4
    for (int j = 0; j < 6; ++j) {
        EXPECT_EQ(s.reach(j) >= 1e-3, s.eigenvalues(j) <= 1e4 * (1 + 1e-12));
    }
    const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(6, 6);
    EXPECT_LT((s.Pr * s.Pr - s.Pr).norm(), 1e-12);
    EXPECT_LT((s.Pf * s.Pf - s.Pf).norm(), 1e-12);
    EXPECT_LT((s.Pr * s.Pf).norm(), 1e-12);
    EXPECT_LT((s.Pr + s.Pf - I).norm(), 1e-12);
}

TEST(Chapter2, rank_of_P12_is_the_shared_elastic_dimension)
{
    // two springs whose elastic spaces are span(e1, e2, e3) and span(e3, e4): shared e3
    Eigen::MatrixXd I = Eigen::MatrixXd::Identity(6, 6);
    Eigen::MatrixXd P1 = projection(I.leftCols(3)), P2 = projection(I.middleCols(2, 2));
    Eigen::MatrixXd P12 = intersection_projection(P1, P2); /* eq. 2-9 */
    EXPECT_EQ(rank(P12, 1e-6), 1);
    EXPECT_LT((P12 - projection(I.col(2))).norm(), 1e-9);
    // and with rotated bases of a 2-D shared space
    Eigen::MatrixXd R = random_spd<6>(1, 2).householderQr().householderQ();
    Eigen::MatrixXd B1(6, 4), B2(6, 3);
    B1 << R.col(0), R.col(1), R.col(2), R.col(3);
    B2 << R.col(0) + R.col(1), R.col(1) - R.col(0), R.col(5);
    EXPECT_EQ(rank(intersection_projection(projection(B1), projection(B2)), 1e-6), 2);
}

namespace {
// a 6-DOF arm (PUMA-like DH) whose tool point holds the object at `where`
SpatialArm puma(const Eigen::Vector3d &base)
{
    SpatialArm a;
    a.dh = {{0, M_PI / 2, 0.4, 0}, {0.4, 0, 0, 0}, {0.05, M_PI / 2, 0, 0}, {0, -M_PI / 2, 0.4, 0},
            {0, M_PI / 2, 0, 0}, {0, 0, 0.1, 0}};
    a.base.translation() = base;
    return a;
}
}  // namespace

TEST(Chapter2, example_2_3_6_two_six_dof_arms_with_six_d_springs_have_twelve_dof)
{
    Eigen::VectorXd q1(6), q2(6);
    q1 << 0.3, 0.5, -0.4, 0.2, 0.6, -0.1;
    q2 << 2.5, 0.4, -0.6, -0.3, 0.5, 0.2;
    SpatialArm a1 = puma({0, 0, 0}), a2 = puma({0.8, 0, 0});
    Eigen::MatrixXd J1 = a1.jacobian(q1), J2 = a2.jacobian(q2);
    ASSERT_EQ(rank(J1), 6);
    ASSERT_EQ(rank(J2), 6);
    Eigen::MatrixXd K1 = random_spd<6>(1e3, 1e4), K2 = random_spd<6>(1e3, 1e4);
    Eigen::MatrixXd G = Eigen::MatrixXd::Identity(6, 6);
    Eigen::VectorXd lim = Eigen::VectorXd::Constant(6, 100.0);
    Split s1 = split_stiffness(K1, G, lim, 1e-3), s2 = split_stiffness(K2, G, lim, 1e-3);
    ASSERT_EQ(s1.elastic_dim(), 6);
    ClosedChain c = analyse_chain(J1, J2, s1, s2, K1, K2);
    EXPECT_EQ(c.p_e, 6);
    EXPECT_EQ(dof_by_count(6, 6, 6, 6, c.p_e), 12); /* eq. 2-11 */
    EXPECT_EQ(c.dof, 12);                            /* eq. 2-19, the Jacobian method */
    EXPECT_EQ(c.mobility, 6);                        /* eq. 2-23 */
    EXPECT_EQ(c.representative.size(), 12u);
    // fixing the representative joints fixes the chain: the rows chosen of Pnw are independent
    Eigen::MatrixXd A(12, c.Pnw.cols());
    for (int k = 0; k < 12; ++k) {
        A.row(k) = c.Pnw.row(c.representative[k]);
    }
    EXPECT_EQ(rank(A, 1e-8), 12); /* eq. 2-20 */
}

TEST(Chapter2, example_2_3_6_computations_keep_the_force_balance)
{
    Eigen::MatrixXd K1 = random_spd<6>(1e3, 1e4), K2 = random_spd<6>(1e3, 1e4);
    Eigen::VectorXd mg(6), df1(6), df(6);
    mg << 0, 0, -4.9, 0, 0, 0;
    df1 << 1e-3, -2e-3, 0.5e-3, 1e-3, 0, -1e-3;
    df << 2e-3, 1e-3, -1e-3, 0, 2e-3, 1e-3;
    // example 1: arm 1's joints and spring given; eq. 2-16 with P12 = V = I
    Eigen::VectorXd df2 = example1_deflection2(K1, K2, df1, mg);
    EXPECT_LT((K1 * df1 + K2 * df2 - mg).norm(), 1e-9);
    // example 2: both arms' joints given, so df1 - df2 = df; the balance still holds
    auto [a, b] = example2_deflections(K1, K2, df, mg);
    EXPECT_LT((a - b - df).norm(), 1e-12);
    EXPECT_LT((K1 * a + K2 * b - mg).norm(), 1e-9);
    // the printed theta_f1 = (K1+K2)^-1 (m g' - K2 theta_f) breaks the mismatch (erratum)
    Eigen::VectorXd printed = (K1 + K2).ldlt().solve(mg - K2 * df);
    EXPECT_GT((printed - b - df).norm(), 1e-4);
}

TEST(Chapter2, mobility_is_six_exactly_when_conditions_one_and_two_hold)
{
    const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(6, 6);
    Eigen::MatrixXd G = I;
    Eigen::VectorXd lim = Eigen::VectorXd::Constant(6, 10.0);
    // springs as diagonal stiffness: 100 N/m is elastic (0.1 m reach), 1e9 is rigid
    auto spring = [](std::vector<int> elastic) {
        Eigen::VectorXd d = Eigen::VectorXd::Constant(6, 1e9);
        for (int k : elastic) {
            d(k) = 100;
        }
        return Eigen::MatrixXd(d.asDiagonal());
    };
    // 3-joint arms moving the object along x, y, z (translations)
    Eigen::MatrixXd Jt = I.leftCols(3);
    // (a) condition 2 fails: both springs are elastic in the rotations, which they then share
    {
        Eigen::MatrixXd K1 = spring({3, 4, 5}), K2 = spring({3, 4, 5});
        Split s1 = split_stiffness(K1, G, lim, 1e-3), s2 = split_stiffness(K2, G, lim, 1e-3);
        Mobility m = mobility_conditions(Jt, Jt, s1, s2);
        EXPECT_TRUE(m.cond1_arm1 && m.cond1_arm2);
        EXPECT_FALSE(m.cond2); /* the springs share their elastic space: condition 2 fails */
        ClosedChain c = analyse_chain(Jt, Jt, s1, s2, K1, K2);
        EXPECT_EQ(c.p_e, 3);
        EXPECT_LT(c.mobility, 6);
    }
    // (b) both hold: arm 1 moves x, y, z with a rotational spring; arm 2 rotates with a translational spring
    {
        Eigen::MatrixXd J2 = I.rightCols(3);
        Eigen::MatrixXd K1 = spring({3, 4, 5}), K2 = spring({0, 1, 2});
        Split s1 = split_stiffness(K1, G, lim, 1e-3), s2 = split_stiffness(K2, G, lim, 1e-3);
        Mobility m = mobility_conditions(Jt, J2, s1, s2);
        EXPECT_TRUE(m.cond1_arm1 && m.cond1_arm2 && m.cond2);
        ClosedChain c = analyse_chain(Jt, J2, s1, s2, K1, K2);
        EXPECT_EQ(c.p_e, 0);
        EXPECT_EQ(c.dof, 6);
        EXPECT_EQ(c.mobility, 6);
        EXPECT_EQ(dof_by_count(3, 3, 3, 3, 0), 6);
    }
    // (c) condition 1 fails: arm 1's spring is elastic in two rotations only
    {
        Eigen::MatrixXd J2 = I.rightCols(3);
        Eigen::MatrixXd K1 = spring({3, 4}), K2 = spring({0, 1, 2});
        Split s1 = split_stiffness(K1, G, lim, 1e-3), s2 = split_stiffness(K2, G, lim, 1e-3);
        Mobility m = mobility_conditions(Jt, J2, s1, s2);
        EXPECT_FALSE(m.cond1_arm1);
        EXPECT_LT(analyse_chain(Jt, J2, s1, s2, K1, K2).mobility, 6);
    }
}

TEST(Chapter2, a_direction_the_force_limits_cannot_deflect_is_rigid_and_changes_the_dof)
{
    // DOF = m + n - 6 + dim(V_f1 + V_f2) (eq. 2-11 rearranged): a direction changes the count
    // when neither spring can be deflected along it. Both tips are stiff about z here:
    // 1e6 N m/rad, which 10 N m turn by 1e-5 rad.
    const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(6, 6);
    Eigen::VectorXd d(6);
    d << 100, 100, 100, 100, 100, 1e6;
    Eigen::MatrixXd K1 = d.asDiagonal(), K2 = K1;
    Eigen::VectorXd lim = Eigen::VectorXd::Constant(6, 10.0);
    Split loose1 = split_stiffness(K1, I, lim, 1e-6), strict1 = split_stiffness(K1, I, lim, 1e-3);
    Split loose2 = split_stiffness(K2, I, lim, 1e-6), strict2 = split_stiffness(K2, I, lim, 1e-3);
    EXPECT_EQ(loose1.elastic_dim(), 6);
    EXPECT_EQ(strict1.elastic_dim(), 5);  // at a 1 mrad reference the stiff direction is rigid
    Eigen::MatrixXd J = I;
    ClosedChain loose = analyse_chain(J, J, loose1, loose2, K1, K2);
    ClosedChain strict = analyse_chain(J, J, strict1, strict2, K1, K2);
    EXPECT_EQ(loose.dof, 12);
    EXPECT_EQ(strict.dof, 11);
    EXPECT_EQ(dof_by_count(6, 6, 6, 6, loose.p_e), 12);
    EXPECT_EQ(dof_by_count(6, 5, 6, 5, strict.p_e), 11);
}

namespace {
// a redundant planar 4-link arm reaching (x, y, phi)
IkProblem planar4()
{
    static PlanarArm arm({{0.3, 0.15, 1, 0.01}, {0.25, 0.12, 1, 0.01}, {0.2, 0.1, 1, 0.01}, {0.1, 0.05, 1, 0.01}},
                         {0, 0}, 0);
    IkProblem p;
    p.f = [](const VecX &q) { return VecX(arm.pose(q)); };
    p.jacobian = [](const VecX &q) { return arm.jacobian(q); };
    p.objective = [](const VecX &q) { return 0.5 * q.squaredNorm(); };  // keep the joints near zero
    p.gradient = [](const VecX &q) { return q; };
    return p;
}
}  // namespace

TEST(IK, pseudo_inverse_iteration_reaches_the_pose_and_improves_its_objective_monotonically)
{
    IkProblem p = planar4();
    VecX x_d(3);
    x_d << 0.45, 0.35, 0.9;
    VecX q0(4);
    q0 << 0.2, 0.4, 0.3, 0.1;
    IkResult r = ik_pseudo_inverse(p, x_d, q0, 0.05, 5000, 1e-12);
    EXPECT_TRUE(r.converged);
    EXPECT_LT(r.residual, 1e-9);
    // once on the pose, every null-space step lowers the objective
    int on = 0;
    while (on + 1 < (int)r.objective.size() && (p.f(q0) - x_d).norm() > 0 && on < 5) {
        ++on;
    }
    for (size_t k = on + 1; k < r.objective.size(); ++k) {
        EXPECT_LE(r.objective[k], r.objective[k - 1] + 1e-12) << k;
    }
}

TEST(IK, changs_method_reaches_the_pose_and_satisfies_2_33)
{
    IkProblem p = planar4();
    VecX x_d(3);
    x_d << 0.45, 0.35, 0.9;
    VecX q0(4);
    q0 << 0.2, 0.4, 0.3, 0.1;
    IkResult c = ik_chang(p, x_d, q0);
    EXPECT_TRUE(c.converged);
    EXPECT_LT(c.residual, 1e-9);
    EXPECT_LT(chang_optimality(p, c.theta).norm(), 1e-8); /* eq. 2-33 */
    // the same constrained optimum as the converged pseudo-inverse iteration
    IkResult r = ik_pseudo_inverse(p, x_d, q0, 0.05, 20000, 1e-13);
    EXPECT_NEAR(p.objective(c.theta), p.objective(r.theta), 1e-8);
}

