#include "planar_sim.hpp"

#include <cmath>

namespace tandem::planar_sim {

using narm::planar_A;
using narm::PlanarArm;
using narm::PlanarLink;

namespace {

Matrix3d dA(double phi)
{
    Matrix3d D = Matrix3d::Zero();
    D(0, 0) = -std::sin(phi);
    D(0, 1) = -std::cos(phi);
    D(1, 0) = std::cos(phi);
    D(1, 1) = -std::sin(phi);
    return D;
}

Matrix3d ddA(double phi)
{
    Matrix3d D = Matrix3d::Zero();
    D(0, 0) = -std::cos(phi);
    D(0, 1) = std::sin(phi);
    D(1, 0) = -std::sin(phi);
    D(1, 1) = -std::cos(phi);
    return D;
}

}  // namespace

Config table_config(bool sim4)
{
    Config c;
    c.K[0] = c.K[1] = Vector3d(1.0e3, 2.0e3, 2.0).asDiagonal();   /* Table 3.2 */
    c.M = Vector3d(1.0, 1.0, 1.3e-3).asDiagonal();                /* Table 3.2 */
    if (sim4) {
        c.kpmd = Vector3d(500, 500, 500).asDiagonal();             /* Table 3.7 */
        c.kvmd = Vector3d(45, 45, 45).asDiagonal();
    } else {
        c.kpmd = Vector3d(4.0e3, 2.0e3, 1.0e3).asDiagonal();       /* Table 3.3 */
        c.kvmd = Vector3d(1.3e2, 90, 65).asDiagonal();
    }
    c.kpd = Vector3d(1e4, 1e4, 1e4).asDiagonal();                  /* Table 3.3 */
    c.kvd = Vector3d(2e2, 2e2, 2e2).asDiagonal();
    return c;
}

std::vector<PlanarLink> table_links()
{
    /* Table 3.2: l, g, m, I of links 1..3 (the same for both arms) */
    return {{0.3, 0.15, 0.1, 7.5e-4}, {0.3, 0.15, 0.1, 7.5e-4}, {0.05, 0.025, 0.05, 1.0e-5}};
}

Sim::Sim(const Config &c, const Target &tg) : c_(c), tg_(tg)
{
    arm_.emplace_back(table_links(), Eigen::Vector2d(0, 0), 0.0);
    arm_.emplace_back(table_links(), Eigen::Vector2d(0.1, 0), M_PI);
}

Vector3d Sim::spring(const State &s, int i, Vector3d *dF) const
{
    const double phi = s.X(2);
    const Matrix3d A = planar_A(phi);
    const Vector3d d = arm_[i].pose(s.q[i]) - s.X;
    const Matrix3d AKA = A * c_.K[i] * A.transpose();
    if (dF) {
        const Matrix3d dAKA = (dA(phi) * c_.K[i] * A.transpose() + A * c_.K[i] * dA(phi).transpose()) * s.dX(2);
        *dF = dAKA * d + AKA * (arm_[i].jacobian(s.q[i]) * s.dq[i] - s.dX);
    }
    return AKA * d;
}

void Sim::control(const State &s, double t, Outputs &o) const
{
    Vector3d xmd, vmd, amd, jmd, smd;
    tg_.eval(t, xmd, vmd, amd, jmd, smd);
    Vector3d F[2], dF[2];
    for (int i = 0; i < 2; ++i) {
        F[i] = spring(s, i, &dF[i]);
    }
    const Matrix3d Mi = c_.M.inverse();
    const Vector3d am = Mi * (F[0] + F[1] + f_ext); /* measured motion */
    const Vector3d jm = Mi * (dF[0] + dF[1]);
    const Vector3d e = xmd - s.X, de = vmd - s.dX, dde = amd - am, ddde = jmd - jm;
    const Matrix3d kpm = c_.M * c_.kpmd, kvm = c_.M * c_.kvmd; /* eq. 3-41 */
    /* eq. 3-30 and its derivatives; allocation 1/2 each, no internal force (3.7.3) */
    const Vector3d Fmd = c_.M * amd + kpm * e + kvm * de;
    const Vector3d dFmd = c_.M * jmd + kpm * de + kvm * dde;
    const Vector3d ddFmd = c_.M * smd + kpm * dde + kvm * ddde;
    const double phi = s.X(2), w = s.dX(2), dw = am(2);
    const Matrix3d A = planar_A(phi);
    o.e_obj = e;
    o.de_obj = de;
    o.xmd = xmd;
    for (int i = 0; i < 2; ++i) {
        const Vector3d Fd = 0.5 * Fmd, dFd = 0.5 * dFmd, ddFd = 0.5 * ddFmd;
        const Matrix3d Ki = c_.K[i].inverse();
        /* eq. 3-27: x_id = x_m + A K^-1 A^T F_id, and its exact derivatives (the frame turns) */
        const Matrix3d C = A * Ki * A.transpose();
        const Matrix3d C1 = dA(phi) * Ki * A.transpose() + A * Ki * dA(phi).transpose();
        const Matrix3d C2 = ddA(phi) * Ki * A.transpose() + 2 * dA(phi) * Ki * dA(phi).transpose() +
                            A * Ki * ddA(phi).transpose();
        const Vector3d xd = s.X + C * Fd;
        const Vector3d vd = s.dX + C1 * w * Fd + C * dFd;
        const Vector3d ad = am + (C2 * w * w + C1 * dw) * Fd + 2 * C1 * w * dFd + C * ddFd;
        const PlanarArm &arm = arm_[i];
        const Eigen::MatrixXd J = arm.jacobian(s.q[i]);
        const Eigen::MatrixXd H = arm.inertia(s.q[i]);
        const Matrix3d Jinv = J.inverse();
        const Matrix3d W = Jinv.transpose() * H * Jinv; /* W_i = J^-T H J^-1 */
        const Matrix3d kp = W * c_.kpd - A * c_.K[i] * A.transpose(); /* eq. 3-41, erratum: A K A^-1 */
        const Matrix3d kv = W * c_.kvd;
        const Vector3d x = arm.pose(s.q[i]), v = J * s.dq[i];
        /* eq. 3-29 */
        o.tau[i] = H * Jinv * (ad - arm.jdot_qdot(s.q[i], s.dq[i])) + arm.coriolis(s.q[i], s.dq[i]) * s.dq[i] +
                   J.transpose() * (Fd + kv * (vd - v) + kp * (xd - x));
        o.xd[i] = xd;
        o.x[i] = x;
        o.de_arm[i] = vd - v;
        o.F[i] = F[i];
    }
}

void Sim::deriv(const State &s, double t, State &d) const
{
    Outputs o;
    control(s, t, o);
    for (int i = 0; i < 2; ++i) {
        const PlanarArm &arm = arm_[i];
        const Eigen::MatrixXd H = arm.inertia(s.q[i]);
        const VectorXd rhs = o.tau[i] - arm.coriolis(s.q[i], s.dq[i]) * s.dq[i] -
                             arm.jacobian(s.q[i]).transpose() * o.F[i];
        d.q[i] = s.dq[i];
        d.dq[i] = H.ldlt().solve(rhs);
    }
    d.X = s.dX;
    d.dX = c_.M.inverse() * (o.F[0] + o.F[1] + f_ext);
}

void Sim::rk4(State &s, double t, double h) const
{
    auto axpy = [](const State &a, const State &b, double k) {
        State r = a;
        for (int i = 0; i < 2; ++i) {
            r.q[i] += k * b.q[i];
            r.dq[i] += k * b.dq[i];
        }
        r.X += k * b.X;
        r.dX += k * b.dX;
        return r;
    };
    State k1 = s, k2 = s, k3 = s, k4 = s;
    deriv(s, t, k1);
    deriv(axpy(s, k1, h / 2), t + h / 2, k2);
    deriv(axpy(s, k2, h / 2), t + h / 2, k3);
    deriv(axpy(s, k3, h), t + h, k4);
    for (int i = 0; i < 2; ++i) {
        s.q[i] += h / 6 * (k1.q[i] + 2 * k2.q[i] + 2 * k3.q[i] + k4.q[i]);
        s.dq[i] += h / 6 * (k1.dq[i] + 2 * k2.dq[i] + 2 * k3.dq[i] + k4.dq[i]);
    }
    s.X += h / 6 * (k1.X + 2 * k2.X + 2 * k3.X + k4.X);
    s.dX += h / 6 * (k1.dX + 2 * k2.dX + 2 * k3.dX + k4.dX);
}

State initial_state(const Vector3d &X0)
{
    State s;
    s.q[0] = Vector3d(3 * M_PI / 4, -M_PI / 2, -M_PI / 4); /* Table 3.4, exact */
    s.q[1] = Vector3d(M_PI / 4, M_PI / 2, M_PI / 4);
    s.dq[0] = s.dq[1] = Vector3d::Zero();
    s.X = X0;
    s.dX = Vector3d::Zero();
    return s;
}

Record run(Sim &sim, State s, double T, double t_force, Vector3d force)
{
    Record r;
    const double h = 1e-4;
    const int n = (int)std::lround(T / h);
    for (int k = 0; k <= n; ++k) {
        const double t = k * h;
        sim.f_ext = (t_force >= 0 && t >= t_force) ? force : Vector3d::Zero();
        if (k % 10 == 0) {  // record every 1 ms
            Outputs o;
            sim.control(s, t, o);
            r.t.push_back(t);
            r.e_obj.push_back(o.e_obj);
            r.de_obj.push_back(o.de_obj);
            r.xmd.push_back(o.xmd);
            r.xm.push_back(s.X);
            r.phi.push_back(s.X(2));
            for (int i = 0; i < 2; ++i) {
                r.e_arm[i].push_back(o.xd[i] - o.x[i]);
                r.de_arm[i].push_back(o.de_arm[i]);
                r.x[i].push_back(o.x[i]);
                /* deflection in the object frame: A^T (x_i - x_m) */
                r.defl[i].push_back(planar_A(s.X(2)).transpose() * (o.x[i] - s.X));
            }
        }
        if (k < n) {
            sim.rk4(s, t, h);
        }
    }
    return r;
}

}  // namespace tandem::planar_sim
