#include "planar.hpp"

#include <cmath>

namespace tandem::narm {

PlanarArm::PlanarArm(std::vector<PlanarLink> links, Eigen::Vector2d base, double hand_offset)
    : links_(std::move(links)), base_(base), offset_(hand_offset)
{
}

static std::vector<double> cumulative(const Eigen::VectorXd &q)
{
    std::vector<double> t(q.size());
    double s = 0;
    for (int i = 0; i < q.size(); ++i) {
        s += q(i);
        t[i] = s;
    }
    return t;
}

Eigen::Vector3d PlanarArm::pose(const Eigen::VectorXd &q) const
{
    auto th = cumulative(q);
    Eigen::Vector3d p(base_.x(), base_.y(), th.back() - offset_);
    for (int j = 0; j < dof(); ++j) {
        p.x() += links_[j].l * std::cos(th[j]);
        p.y() += links_[j].l * std::sin(th[j]);
    }
    return p;
}

Eigen::MatrixXd PlanarArm::jacobian(const Eigen::VectorXd &q) const
{
    auto th = cumulative(q);
    const int n = dof();
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(3, n);
    for (int i = 0; i < n; ++i) {
        for (int j = i; j < n; ++j) {
            J(0, i) -= links_[j].l * std::sin(th[j]);
            J(1, i) += links_[j].l * std::cos(th[j]);
        }
        J(2, i) = 1;
    }
    return J;
}

Eigen::Vector3d PlanarArm::jdot_qdot(const Eigen::VectorXd &q, const Eigen::VectorXd &dq) const
{
    auto th = cumulative(q);
    auto w = cumulative(dq);
    Eigen::Vector3d a(0, 0, 0);
    for (int j = 0; j < dof(); ++j) {
        a.x() -= links_[j].l * std::cos(th[j]) * w[j] * w[j];
        a.y() -= links_[j].l * std::sin(th[j]) * w[j] * w[j];
    }
    return a;
}

Eigen::MatrixXd PlanarArm::com_jacobian(const Eigen::VectorXd &q, int k) const
{
    auto th = cumulative(q);
    const int n = dof();
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(2, n);
    for (int i = 0; i <= k; ++i) {
        for (int j = i; j < k; ++j) {
            J(0, i) -= links_[j].l * std::sin(th[j]);
            J(1, i) += links_[j].l * std::cos(th[j]);
        }
        J(0, i) -= links_[k].g * std::sin(th[k]);
        J(1, i) += links_[k].g * std::cos(th[k]);
    }
    return J;
}

Eigen::MatrixXd PlanarArm::com_jacobian_derivative(const Eigen::VectorXd &q, int k, int qj) const
{
    // d/dq_qj of [-sin th_j, cos th_j] is -[cos th_j, sin th_j] when qj <= j
    auto th = cumulative(q);
    const int n = dof();
    Eigen::MatrixXd D = Eigen::MatrixXd::Zero(2, n);
    for (int i = 0; i <= k; ++i) {
        for (int j = i; j < k; ++j) {
            if (qj <= j) {
                D(0, i) -= links_[j].l * std::cos(th[j]);
                D(1, i) -= links_[j].l * std::sin(th[j]);
            }
        }
        if (qj <= k) {
            D(0, i) -= links_[k].g * std::cos(th[k]);
            D(1, i) -= links_[k].g * std::sin(th[k]);
        }
    }
    return D;
}

Eigen::MatrixXd PlanarArm::inertia(const Eigen::VectorXd &q) const
{
    const int n = dof();
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n);
    for (int k = 0; k < n; ++k) {
        Eigen::MatrixXd Jv = com_jacobian(q, k);
        Eigen::RowVectorXd Jw = Eigen::RowVectorXd::Zero(n);
        Jw.head(k + 1).setOnes();
        // kinetic energy of 3.7.1: (1/2) m_k |v_k|^2 + (1/2) I_k (sum of joint rates)^2
        H += links_[k].m * Jv.transpose() * Jv + links_[k].I * Jw.transpose() * Jw;
    }
    return H;
}

Eigen::MatrixXd PlanarArm::inertia_derivative(const Eigen::VectorXd &q, int j) const
{
    const int n = dof();
    Eigen::MatrixXd dH = Eigen::MatrixXd::Zero(n, n);
    for (int k = 0; k < n; ++k) {
        Eigen::MatrixXd Jv = com_jacobian(q, k), dJ = com_jacobian_derivative(q, k, j);
        dH += links_[k].m * (dJ.transpose() * Jv + Jv.transpose() * dJ);
    }
    return dH;
}

Eigen::MatrixXd PlanarArm::coriolis(const Eigen::VectorXd &q, const Eigen::VectorXd &dq) const
{
    const int n = dof();
    std::vector<Eigen::MatrixXd> dH(n);
    for (int k = 0; k < n; ++k) {
        dH[k] = inertia_derivative(q, k);
    }
    Eigen::MatrixXd C = Eigen::MatrixXd::Zero(n, n);
    for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
            for (int k = 0; k < n; ++k) {
                // Christoffel symbols of the first kind
                C(i, j) += 0.5 * (dH[k](i, j) + dH[j](i, k) - dH[i](j, k)) * dq(k);
            }
        }
    }
    return C;
}

Eigen::Matrix3d planar_A(double phi)
{
    Eigen::Matrix3d A = Eigen::Matrix3d::Identity();
    A(0, 0) = std::cos(phi);
    A(0, 1) = -std::sin(phi);
    A(1, 0) = std::sin(phi);
    A(1, 1) = std::cos(phi);
    return A;
}

}  // namespace tandem::narm
