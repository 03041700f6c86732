#include "narm.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace tandem::narm {

Eigen::Matrix4d orientation_update(const Eigen::Matrix4d &T, const Eigen::Vector3d &omega, double dt)
{
    Eigen::Matrix4d dT = Eigen::Matrix4d::Identity(); /* eq. 3-5 */
    dT(0, 1) = -dt * omega.z();
    dT(0, 2) = dt * omega.y();
    dT(1, 0) = dt * omega.z();
    dT(1, 2) = -dt * omega.x();
    dT(2, 0) = -dt * omega.y();
    dT(2, 1) = dt * omega.x();
    Eigen::Matrix4d out = T * dT;
    // the first-order dT is not a rotation: project the 3x3 block back (polar decomposition)
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(out.block<3, 3>(0, 0), Eigen::ComputeFullU | Eigen::ComputeFullV);
    out.block<3, 3>(0, 0) = svd.matrixU() * svd.matrixV().transpose();
    return out;
}

Vec<6> newton_euler_force(double m, const Eigen::Vector3d &I_principal, const Eigen::Matrix3d &R,
                          const Eigen::Vector3d &omega, const Vec<6> &acc, double g)
{
    Eigen::Matrix3d Ip = R * I_principal.asDiagonal() * R.transpose(); /* I' = R I R^T */
    Vec<6> F;
    F.head<3>() = m * acc.head<3>() + m * Eigen::Vector3d(0, 0, g); /* eq. 3-8, z up */
    F.tail<3>() = Ip * acc.tail<3>() + omega.cross(Ip * omega);
    return F;
}

VecX allocate_pinv(const std::vector<MatX> &J, const VecX &F_o, const VecX &z)
{
    const int d = (int)F_o.size();
    int cols = 0;
    for (auto &j : J) {
        cols += (int)j.rows();
    }
    MatX Jt(d, cols); /* eq. 3-9: J_t = [J_1^T ... J_n^T] */
    int c = 0;
    for (auto &j : J) {
        Jt.block(0, c, d, j.rows()) = j.transpose();
        c += (int)j.rows();
    }
    MatX Jp = pinv(Jt);
    return Jp * F_o + (MatX::Identity(cols, cols) - Jp * Jt) * z; /* eq. 3-10 */
}

MatX stiffness_transform(const MatX &K_h, const MatX &J_h) { return J_h.transpose() * K_h * J_h; /* eq. 2-2 */ }

int rank(const MatX &A, double tol)
{
    if (A.size() == 0) {
        return 0;
    }
    Eigen::JacobiSVD<MatX> svd(A);
    const auto &s = svd.singularValues();
    int r = 0;
    for (int i = 0; i < s.size(); ++i) {
        r += s(i) > tol * std::max(1.0, s(0)) ? 1 : 0;
    }
    return r;
}

MatX pinv(const MatX &A, double tol)
{
    Eigen::JacobiSVD<MatX> svd(A, Eigen::ComputeThinU | Eigen::ComputeThinV);
    const auto &s = svd.singularValues();
    VecX inv = VecX::Zero(s.size());
    for (int i = 0; i < s.size(); ++i) {
        if (s(i) > tol * std::max(1.0, s(0))) {
            inv(i) = 1.0 / s(i);
        }
    }
    return svd.matrixV() * inv.asDiagonal() * svd.matrixU().transpose();
}

MatX projection(const MatX &V)
{
    if (V.cols() == 0) {
        return MatX::Zero(V.rows(), V.rows());
    }
    return V * pinv(V.transpose() * V) * V.transpose(); /* eq. 2-8 */
}

MatX intersection_projection(const MatX &P1, const MatX &P2)
{
    return 2.0 * P1 * pinv(P1 + P2) * P2; /* eq. 2-9 / 2-15 */
}

Split split_stiffness(const MatX &K, const MatX &G, const VecX &limits, double delta_ref)
{
    Eigen::SelfAdjointEigenSolver<MatX> es(K); /* eq. 2-3: K' = U^-1 K U */
    Split s;
    s.eigenvalues = es.eigenvalues();
    s.U = es.eigenvectors();
    const int n = (int)K.rows();
    s.reach = VecX(n);
    std::vector<int> rigid, elastic;
    for (int j = 0; j < n; ++j) {
        // the largest force a u_j the actuators can make: |(G^T u_j)_k| a <= limit_k
        VecX per_unit = G.transpose() * s.U.col(j);
        double a = INFINITY;
        for (int k = 0; k < per_unit.size(); ++k) {
            if (std::fabs(per_unit(k)) > 1e-15) {
                a = std::min(a, limits(k) / std::fabs(per_unit(k)));
            }
        }
        s.reach(j) = a / s.eigenvalues(j); /* eq. 2-6: z = K'^-1 f along u_j */
        (s.reach(j) >= delta_ref ? elastic : rigid).push_back(j);
    }
    s.Vr = MatX(n, rigid.size()); /* eq. 2-7 */
    s.Vf = MatX(n, elastic.size());
    for (size_t k = 0; k < rigid.size(); ++k) {
        s.Vr.col(k) = s.U.col(rigid[k]);
    }
    for (size_t k = 0; k < elastic.size(); ++k) {
        s.Vf.col(k) = s.U.col(elastic[k]);
    }
    s.Pr = projection(s.Vr);
    s.Pf = projection(s.Vf);
    return s;
}

int dof_by_count(int m, int me, int n, int ne, int p_e)
{
    const int joints = m + me + n + ne;
    return 6 * (joints - 1) - 5 * joints - p_e; /* eq. 2-11 */
}

// Greedily the first columns of A that stay linearly independent, at most `limit`.
static std::vector<int> independent_columns(const MatX &A, int limit, double tol)
{
    std::vector<int> pick;
    MatX cols(A.rows(), 0);
    for (int j = 0; j < A.cols() && (int)pick.size() < limit; ++j) {
        MatX t(A.rows(), cols.cols() + 1);
        t << cols, A.col(j);
        if (rank(t, tol) == t.cols()) {
            cols = t;
            pick.push_back(j);
        }
    }
    return pick;
}

ClosedChain analyse_chain(const MatX &J1, const MatX &J2, const Split &s1, const Split &s2, const MatX &K1,
                          const MatX &K2)
{
    ClosedChain c;
    const int d = (int)J1.rows();
    c.m = (int)J1.cols();
    c.n = (int)J2.cols();
    c.me = s1.elastic_dim();
    c.ne = s2.elastic_dim();
    const int N = c.m + c.me + c.n + c.ne;
    // eq. 2-12: manipulator A runs from arm 1's base through the object to arm 2's
    // base; arm 2's joints (and spring) are traversed backwards.
    c.J0 = MatX(d, N);
    c.J0 << J1, s1.Vf, -J2, -s2.Vf;
    c.P12 = intersection_projection(s1.Pf, s2.Pf); /* eq. 2-15 */
    c.p_e = rank(c.P12, 1e-6);
    c.H = MatX::Zero(d, N); /* eq. 2-17 */
    c.H.block(0, c.m, d, c.me) = c.P12 * K1 * s1.Vf;
    c.H.block(0, c.m + c.me + c.n, d, c.ne) = c.P12 * K2 * s2.Vf;
    c.W = MatX(2 * d, N); /* eq. 2-18 */
    c.W << c.J0, c.H;
    c.Pnw = MatX::Identity(N, N) - pinv(c.W) * c.W; /* eq. 2-19 */
    c.dof = rank(c.Pnw, 1e-8);
    // eq. 2-22: the object moves with arm 1's hand (joints and equivalent joints)
    c.Jo = MatX::Zero(d, N);
    c.Jo.block(0, 0, d, c.m) = J1;
    c.Jo.block(0, c.m, d, c.me) = s1.Vf;
    c.mobility = rank(c.Jo * c.Pnw, 1e-8); /* eq. 2-23 */
    // eq. 2-20: pick joints greedily whose rows of Pnw are independent
    c.representative = independent_columns(c.Pnw.transpose(), c.dof, 1e-8);
    return c;
}

Mobility mobility_conditions(const MatX &J1, const MatX &J2, const Split &s1, const Split &s2)
{
    Mobility m;
    m.task_dim = (int)J1.rows();
    MatX a1(J1.rows(), J1.cols() + s1.Vf.cols()), a2(J2.rows(), J2.cols() + s2.Vf.cols());
    a1 << J1, s1.Vf;
    a2 << J2, s2.Vf;
    m.cond1_arm1 = rank(a1) == m.task_dim;
    m.cond1_arm2 = rank(a2) == m.task_dim;
    m.cond2 = rank(intersection_projection(s1.Pf, s2.Pf), 1e-6) == 0;
    return m;
}

VecX example1_deflection2(const MatX &K1, const MatX &K2, const VecX &df1, const VecX &mg)
{
    return K2.ldlt().solve(mg - K1 * df1); /* eq. 2-16 with P12 = V = I */
}

std::pair<VecX, VecX> example2_deflections(const MatX &K1, const MatX &K2, const VecX &df, const VecX &mg)
{
    Eigen::LDLT<MatX> s(K1 + K2);
    return {s.solve(mg + K2 * df), s.solve(mg - K1 * df)};
}

// one link's transform: Rot_z(q + offset) Trans_z(d) Trans_x(a) Rot_x(alpha)
static Eigen::Isometry3d dh_link(const DH &p, double q)
{
    Eigen::Isometry3d T(Eigen::AngleAxisd(q + p.offset, Eigen::Vector3d::UnitZ()));
    return T * Eigen::Translation3d(p.a, 0, p.d) * Eigen::AngleAxisd(p.alpha, Eigen::Vector3d::UnitX());
}

Eigen::Isometry3d SpatialArm::fk(const VecX &q) const
{
    Eigen::Isometry3d T = base;
    for (size_t k = 0; k < dh.size(); ++k) {
        T = T * dh_link(dh[k], q((int)k));
    }
    return T * tool;
}

MatX SpatialArm::jacobian(const VecX &q) const
{
    const int n = (int)dh.size();
    MatX J(6, n);
    const Eigen::Vector3d tip = fk(q).translation();
    Eigen::Isometry3d T = base;
    for (int k = 0; k < n; ++k) {
        const Eigen::Vector3d z = T.linear().col(2), o = T.translation();
        J.block<3, 1>(0, k) = z.cross(tip - o);
        J.block<3, 1>(3, k) = z;
        T = T * dh_link(dh[k], q(k));
    }
    return J;
}

IkResult ik_pseudo_inverse(const IkProblem &p, const VecX &x_d, VecX theta, double k, int max_iter, double tol)
{
    IkResult r;
    r.converged = false;
    for (r.iterations = 0; r.iterations < max_iter; ++r.iterations) {
        MatX J = p.jacobian(theta);
        MatX Jp = pinv(J);
        VecX y = -k * p.gradient(theta); /* eq. 2-27: y = k dPI/dtheta with PI = -H */
        VecX null_step = (MatX::Identity(theta.size(), theta.size()) - Jp * J) * y;
        VecX step = Jp * (x_d - p.f(theta)) + null_step; /* eq. 2-26 */
        theta += step;
        r.objective.push_back(p.objective(theta));
        if ((x_d - p.f(theta)).norm() < tol && null_step.norm() < tol) {
            r.converged = true;
            break;
        }
    }
    r.theta = theta;
    r.residual = (x_d - p.f(theta)).norm();
    return r;
}

VecX chang_optimality(const IkProblem &p, const VecX &theta)
{
    MatX J = p.jacobian(theta);
    VecX h = p.gradient(theta);
    std::vector<int> mi = independent_columns(J, (int)J.rows(), 1e-9); /* m independent rows of J^T */
    std::vector<int> rest;
    for (int j = 0; j < theta.size(); ++j) {
        if (std::find(mi.begin(), mi.end(), j) == mi.end()) {
            rest.push_back(j);
        }
    }
    const int m = (int)mi.size();
    MatX Jm(m, m), Jr(rest.size(), m); /* rows of J^T */
    VecX hm(m), hr(rest.size());
    for (int a = 0; a < m; ++a) {
        Jm.row(a) = J.col(mi[a]).transpose();
        hm(a) = h(mi[a]);
    }
    for (size_t a = 0; a < rest.size(); ++a) {
        Jr.row(a) = J.col(rest[a]).transpose();
        hr(a) = h(rest[a]);
    }
    return Jr * Jm.inverse() * hm - hr; /* eq. 2-33 */
}

IkResult ik_chang(const IkProblem &p, const VecX &x_d, VecX theta, int max_iter, double tol)
{
    IkResult r;
    r.converged = false;
    auto G = [&](const VecX &th) {
        VecX F = p.f(th) - x_d; /* eq. 2-28 */
        VecX opt = chang_optimality(p, th);
        VecX g(F.size() + opt.size());
        g << F, opt;
        return g;
    };
    const int n = (int)theta.size();
    for (r.iterations = 0; r.iterations < max_iter; ++r.iterations) {
        VecX g = G(theta);
        r.objective.push_back(p.objective(theta));
        if (g.norm() < tol) {
            r.converged = true;
            break;
        }
        // Newton on the n equations, Jacobian by central differences
        MatX Jg(g.size(), n);
        const double h = 1e-6;
        for (int j = 0; j < n; ++j) {
            VecX a = theta, b = theta;
            a(j) += h;
            b(j) -= h;
            Jg.col(j) = (G(a) - G(b)) / (2 * h);
        }
        theta -= Jg.colPivHouseholderQr().solve(g);
    }
    r.theta = theta;
    r.residual = (x_d - p.f(theta)).norm();
    return r;
}

}  // namespace tandem::narm
