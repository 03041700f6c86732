// narm.hpp - the general theory of thesis chapters 2-3 for n arms whose tips
// are modelled by stiffness matrices, in a 3-D (planar: x, y, phi) or 6-D
// task space. Eigen, double precision; fixed-size where the size is known, and
// the control step (ElasticLaw::step) allocates nothing.
//
// Thesis errata carried here (docs/errata.md; some found while deriving):
//  - eq. 3-41 prints K_pi = W_i K_pid - A_i^-1 K_i A_i; 3-33 needs A_i K_i A_i^-1.
//  - eq. 3-28: its left side should read x_id and its viscous sign follows 3-32.
//  - the E_i block of 3-39 should carry K_vi (as 3-33), not A K_vi A^-1.
//  - 2.3.6 example 2 prints theta_f1 = (K1+K2)^-1 (m g' - K2 theta_f); the balance
//    K1 theta_f1 + K2 theta_f2 = m g' with theta_f1 - theta_f2 = theta_f gives +K2 theta_f.
//  - 2.3.6 example 1 prints theta_f2 = K2^-1 K1 (m g' - theta_f1); the same balance
//    gives theta_f2 = K2^-1 (m g' - K1 theta_f1).
#pragma once

#include <Eigen/Dense>

#include <array>
#include <functional>
#include <vector>

namespace tandem::narm {

template <int D>
using Vec = Eigen::Matrix<double, D, 1>;
template <int D>
using Mat = Eigen::Matrix<double, D, D>;
using MatX = Eigen::MatrixXd;
using VecX = Eigen::VectorXd;

// ---------------------------------------------------------------- chapter 3

// eq. 3-5: T(t + dt) = T(t) * dT, dT the small rotation by omega dt (in the
// frame's own axes), re-orthonormalised so that rounding does not accumulate.
Eigen::Matrix4d orientation_update(const Eigen::Matrix4d &T, const Eigen::Vector3d &omega, double dt);

// eq. 3-8: the force and moment the object needs, F_d = M a_d + Phi, with
// M = diag(m, m, m, R I R^T) and Phi = [m g; -w x (I' w)] (g points down -z
// of the reference frame; the moment's sign as printed in 3-8 for torque
// supplied by the arms).
Vec<6> newton_euler_force(double m, const Eigen::Vector3d &I_principal, const Eigen::Matrix3d &R,
                          const Eigen::Vector3d &omega, const Vec<6> &acc, double g = 9.81);

// eq. 3-9/3-10: F = J_t^+ F_o + (I - J_t^+ J_t) z, with J_t = [J_1^T ... J_n^T].
VecX allocate_pinv(const std::vector<MatX> &J, const VecX &F_o, const VecX &z);

// eq. 3-11..3-13, 3.4.2: per-direction and per-component allocation: arm i
// takes S_ff,i of the feedforward part and S_fb,i of the feedback part
// (diagonal shares per task direction, summing to I over the arms), plus the
// internal force f_in,i (summing to zero).
template <int D>
std::vector<Vec<D>> allocate_split(const Vec<D> &f_ff, const Vec<D> &f_fb, const std::vector<Mat<D>> &S_ff,
                                   const std::vector<Mat<D>> &S_fb, const std::vector<Vec<D>> &f_in)
{
    std::vector<Vec<D>> out(S_ff.size());
    for (size_t i = 0; i < S_ff.size(); ++i) {
        out[i] = S_ff[i] * f_ff + S_fb[i] * f_fb + f_in[i];
    }
    return out;
}

// eq. 3-24 (rigid arms, 3.5): W = M + sum J^-T H J^-1, K_pm = W K_pmd, K_vm = W K_vmd.
template <int D>
struct RigidGains {
    Mat<D> W, kpm, kvm;
};
template <int D>
RigidGains<D> rigid_gains(const Mat<D> &M, const std::vector<Mat<D>> &W_arm, const Mat<D> &kpmd, const Mat<D> &kvmd)
{
    RigidGains<D> g;
    g.W = M;
    for (const auto &w : W_arm) {
        g.W += w;
    }
    g.kpm = g.W * kpmd;
    g.kvm = g.W * kvmd;
    return g;
}

// The elastic-arm law of 3.6 for N arms in a D-dimensional task space, tips
// without viscosity (as the thesis's simulation). Everything is in the
// reference frame; A_i is the 6x6 (or 3x3) rotation of eq. 3-26 taking object
// to reference axes; K_i is the tip stiffness in the object frame.
template <int D, int N>
struct ElasticLaw {
    struct Gains {
        Mat<D> kpm, kvm;
        std::array<Mat<D>, N> kp, kv;
    };
    struct Design {
        Mat<D> kpmd, kvmd;
        std::array<Mat<D>, N> kpd, kvd;
    };

    // eq. 3-41 (erratum applied): K_pm = M K_pmd, K_vm = M K_vmd,
    // K_pi = W_i K_pid - A_i K_i A_i^-1, K_vi = W_i K_vid.
    static Gains gains(const Design &d, const Mat<D> &M, const std::array<Mat<D>, N> &W,
                       const std::array<Mat<D>, N> &K, const std::array<Mat<D>, N> &A)
    {
        Gains g;
        g.kpm = M * d.kpmd;
        g.kvm = M * d.kvmd;
        for (int i = 0; i < N; ++i) {
            g.kp[i] = W[i] * d.kpd[i] - A[i] * K[i] * A[i].transpose();
            g.kv[i] = W[i] * d.kvd[i];
        }
        return g;
    }

    // The gains the thesis prints in 3-41 (A^-1 K A): kept to show the erratum.
    static Gains gains_as_printed(const Design &d, const Mat<D> &M, const std::array<Mat<D>, N> &W,
                                  const std::array<Mat<D>, N> &K, const std::array<Mat<D>, N> &A)
    {
        Gains g = gains(d, M, W, K, A);
        for (int i = 0; i < N; ++i) {
            g.kp[i] = W[i] * d.kpd[i] - A[i].transpose() * K[i] * A[i];
        }
        return g;
    }

    // eq. 3-39: the error system e_t' = E e_t, e_t = [e, e', e_1, e_1', ..., e_N, e_N'],
    // for the gains g (which may be any, e.g. the printed ones).
    static Eigen::Matrix<double, 2 * D * (N + 1), 2 * D * (N + 1)> error_system(
        const Gains &g, const Mat<D> &M, const std::array<Mat<D>, N> &W, const std::array<Mat<D>, N> &K,
        const std::array<Mat<D>, N> &A)
    {
        constexpr int S = 2 * D * (N + 1);
        Eigen::Matrix<double, S, S> E = Eigen::Matrix<double, S, S>::Zero();
        const Mat<D> Mi = M.inverse();
        const Mat<D> I = Mat<D>::Identity();
        E.template block<D, D>(0, D) = I;
        E.template block<D, D>(D, 0) = -Mi * g.kpm;  // Q
        E.template block<D, D>(D, D) = -Mi * g.kvm;
        for (int i = 0; i < N; ++i) {
            const int o = 2 * D * (i + 1);
            const Mat<D> AKA = A[i] * K[i] * A[i].transpose();
            const Mat<D> Wi = W[i].inverse();
            E.template block<D, D>(D, o) = Mi * AKA;                        // Q_i (eq. 3-38)
            E.template block<D, D>(o, o + D) = I;                           // E_i (eq. 3-37)
            E.template block<D, D>(o + D, o) = -Wi * (g.kp[i] + AKA);
            E.template block<D, D>(o + D, o + D) = -Wi * g.kv[i];           // K_vi, erratum of 3-39
        }
        return E;
    }
};

// One step of the elastic law for N arms actuated in task space (J = I, as
// the linear testbed or a linearised arm), tips without viscosity, frames
// fixed (A constant): from the states, the payload target and the measured
// payload acceleration, the command u_i of eq. 3-29. Allocation: equal shares.
template <int D, int N>
struct TaskSpaceLaw {
    using Law = ElasticLaw<D, N>;
    typename Law::Gains g;
    Mat<D> M, Mi;
    std::array<Mat<D>, N> W, AKA, C;  // AKA = A K A^T, C = A K^-1 A^T
    void configure(const typename Law::Design &d, const Mat<D> &M_, const std::array<Mat<D>, N> &W_,
                   const std::array<Mat<D>, N> &K, const std::array<Mat<D>, N> &A, bool printed_gains = false)
    {
        M = M_;
        Mi = M.inverse();
        W = W_;
        g = printed_gains ? Law::gains_as_printed(d, M, W, K, A) : Law::gains(d, M, W, K, A);
        for (int i = 0; i < N; ++i) {
            AKA[i] = A[i] * K[i] * A[i].transpose();
            C[i] = A[i] * K[i].inverse() * A[i].transpose();
        }
    }
    // states: payload xm, vm; hands x[i], v[i]; target held at xmd (rates zero)
    void step(const Vec<D> &xmd, const Vec<D> &xm, const Vec<D> &vm, const std::array<Vec<D>, N> &x,
              const std::array<Vec<D>, N> &v, std::array<Vec<D>, N> &u) const
    {
        Vec<D> Fs = Vec<D>::Zero(), dFs = Vec<D>::Zero();
        for (int i = 0; i < N; ++i) {
            Fs += AKA[i] * (x[i] - xm);
            dFs += AKA[i] * (v[i] - vm);
        }
        const Vec<D> am = Mi * Fs, jm = Mi * dFs;  // measured motion (no external force here)
        const Vec<D> e = xmd - xm, de = -vm, dde = -am, ddde = -jm;
        const Vec<D> F0 = g.kpm * e + g.kvm * de;    /* eq. 3-30 (target at rest) */
        const Vec<D> F1 = g.kpm * de + g.kvm * dde;
        const Vec<D> F2 = g.kpm * dde + g.kvm * ddde;
        for (int i = 0; i < N; ++i) {
            const Vec<D> xd = xm + C[i] * F0 / N;   /* eq. 3-27 */
            const Vec<D> vd = vm + C[i] * F1 / N;
            const Vec<D> ad = am + C[i] * F2 / N;
            u[i] = W[i] * ad + F0 / N + g.kv[i] * (vd - v[i]) + g.kp[i] * (xd - x[i]); /* eq. 3-29 */
        }
    }
};

// ---------------------------------------------------------------- chapter 2

// eq. 2-2: stiffness K_h given in the hand frame seen from the object frame.
MatX stiffness_transform(const MatX &K_h, const MatX &J_h);

// eq. 2-3..2-7: split a stiffness matrix (in the object frame) into its rigid
// and elastic spaces. Direction u_j (eigenvector, eigenvalue lambda_j) is
// elastic when the force the actuators can push along it, f_j, deflects it by
// at least delta_ref: f_j / lambda_j >= delta_ref. f_j comes from the limits:
// the largest a with |(G^T (a u_j))_k| <= limit_k for all k, where G maps tip
// force to actuator effort (the arm's Jacobian, tau = J^T F).
struct Split {
    VecX eigenvalues;        // ascending
    MatX U;                  // eigenvectors (columns)
    VecX reach;              // deflection the limits can make along each u_j
    MatX Vr, Vf;             // rigid and elastic bases (eq. 2-7)
    MatX Pr, Pf;             // projections (eq. 2-8)
    int elastic_dim() const { return (int)Vf.cols(); }
};
Split split_stiffness(const MatX &K, const MatX &J_force_to_effort, const VecX &effort_limits, double delta_ref);

// eq. 2-8: orthogonal projection onto the column space of V (V orthonormal or not).
MatX projection(const MatX &V);

// eq. 2-9/2-15: projection onto the intersection of the ranges of two
// orthogonal projections, P_12 = 2 P_1 (P_1 + P_2)^+ P_2.
MatX intersection_projection(const MatX &P1, const MatX &P2);

int rank(const MatX &A, double tol = 1e-9);
MatX pinv(const MatX &A, double tol = 1e-10);

// eq. 2-11: DOF of the closed chain from counts (spatial mechanisms):
// d = 6 (m + me + n + ne - 1) - 5 (m + me + n + ne) - p_e.
int dof_by_count(int m, int me, int n, int ne, int p_e);

// The closed chain of two arms holding one object (2.3.2-2.3.5), linearised
// at a pose. J1, J2: each arm's Jacobian from its joints to its hand twist in
// the object frame (6 x m, 6 x n, or 3 x . for planar); K1, K2 and their
// splits. The equivalent joints of arm i move the hand along V_fi.
struct ClosedChain {
    MatX J0;     // eq. 2-12: [J1, Vf1, -J2, -Vf2] (base of arm 2 as end effector)
    MatX H;      // eq. 2-17: [0, P12 K1 Vf1, 0, P12 K2 Vf2]
    MatX W;      // eq. 2-18: [J0; H]
    MatX Pnw;    // eq. 2-19: I - W^+ W
    MatX Jo;     // eq. 2-22: object twist from all joints (through arm 1)
    MatX P12;
    int p_e;            // shared elastic dimension = rank P12
    int dof;            // s = rank Pnw
    int mobility;       // rank Jo Pnw (eq. 2-23)
    std::vector<int> representative;  // s joints whose rows of Pnw have rank s (eq. 2-20)
    int m, me, n, ne;
};
ClosedChain analyse_chain(const MatX &J1, const MatX &J2, const Split &s1, const Split &s2, const MatX &K1,
                          const MatX &K2);

// Conditions of 2.3.5 for 6-D object mobility when each arm has 6 DOF with its
// equivalent joints: (1) each arm's [J_i, V_fi] has full task rank;
// (2) the springs share no elastic space (rank P12 = 0).
struct Mobility {
    bool cond1_arm1, cond1_arm2, cond2;
    int task_dim;
};
Mobility mobility_conditions(const MatX &J1, const MatX &J2, const Split &s1, const Split &s2);

// 2.3.6, example 1: arm 1's joints and spring deflections given; the balance
// K1 df1 + K2 df2 = m g' gives arm 2's deflection (printed form is garbled).
VecX example1_deflection2(const MatX &K1, const MatX &K2, const VecX &df1, const VecX &mg);
// 2.3.6, example 2: both arms' joints given, so df1 - df2 = df (their hands'
// mismatch); with the balance: df1 = (K1+K2)^-1 (m g' + K2 df) (printed with
// -K2 df: erratum), df2 = (K1+K2)^-1 (m g' - K1 df).
std::pair<VecX, VecX> example2_deflections(const MatX &K1, const MatX &K2, const VecX &df, const VecX &mg);

// A serial arm in space from Denavit-Hartenberg parameters (standard
// convention: Rot_z(theta) Trans_z(d) Trans_x(a) Rot_x(alpha)).
struct DH {
    double a, alpha, d, offset;
};
struct SpatialArm {
    std::vector<DH> dh;
    Eigen::Isometry3d base = Eigen::Isometry3d::Identity(), tool = Eigen::Isometry3d::Identity();
    Eigen::Isometry3d fk(const VecX &q) const;
    // geometric Jacobian of the tool point: [v; w] in the base's reference frame (6 x n)
    MatX jacobian(const VecX &q) const;
};

// ------------------------------------------------------------------- 2.4 IK

struct IkProblem {
    std::function<VecX(const VecX &)> f;        // forward kinematics x(theta)
    std::function<MatX(const VecX &)> jacobian; // dx/dtheta
    std::function<double(const VecX &)> objective;   // H(theta) to minimise
    std::function<VecX(const VecX &)> gradient;      // dH/dtheta
};

struct IkResult {
    VecX theta;
    double residual;                 // |f(theta) - x_d|
    std::vector<double> objective;   // per iteration
    int iterations;
    bool converged;
};

// eq. 2-26/2-27: d theta = J^+ (x_d - x) + (I - J^+ J) y, y = -k dH/dtheta,
// iterated until the pose is reached and the objective settles.
IkResult ik_pseudo_inverse(const IkProblem &p, const VecX &x_d, VecX theta, double k = 0.1, int max_iter = 2000,
                           double tol = 1e-12);

// eq. 2-28..2-33 (Chang): solve F(theta) = f(theta) - x_d = 0 together with
// J_{n-m} J_m^-1 h_m - h_{n-m} = 0 (J here is dF/dtheta^T's rows split by
// choosing m independent joints) by Newton's method.
IkResult ik_chang(const IkProblem &p, const VecX &x_d, VecX theta, int max_iter = 100, double tol = 1e-12);
// The residual of eq. 2-33 at theta (for checking a solution).
VecX chang_optimality(const IkProblem &p, const VecX &theta);

}  // namespace tandem::narm
