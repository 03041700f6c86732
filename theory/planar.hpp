// planar.hpp - planar serial arms (thesis 3.7.1) and the elastic cooperative
// law for planar tasks (x, y, phi), with the hand targets' time derivatives
// taken exactly (the object frame turns, so A(phi) K^-1 A^T moves too).
//
// Dynamics from the Lagrangian of 3.7.1: H from the links' centre-of-mass
// Jacobians, C from H's Christoffel symbols. Errata: in the printed H11 and H12
// the term "2 l1 g3 c3" should read 2 l2 g3 c3; the printed Coriolis matrix is
// garbled (e.g. C31 carries a bare m3 l2 g3 s3), so it is derived, not copied.
#pragma once

#include <Eigen/Dense>

#include <vector>

namespace tandem::narm {

struct PlanarLink {
    double l, g, m, I;  // length, distance to the centre of mass, mass, inertia about it
};

class PlanarArm {
public:
    PlanarArm(std::vector<PlanarLink> links, Eigen::Vector2d base, double hand_offset);
    int dof() const { return (int)links_.size(); }
    // hand pose (x, y, phi); phi is the hand angle less hand_offset, so that a
    // hand whose tip spring is undeflected has the object's pose
    Eigen::Vector3d pose(const Eigen::VectorXd &q) const;
    Eigen::MatrixXd jacobian(const Eigen::VectorXd &q) const;               // d pose / dq
    Eigen::Vector3d jdot_qdot(const Eigen::VectorXd &q, const Eigen::VectorXd &dq) const;
    Eigen::MatrixXd inertia(const Eigen::VectorXd &q) const;                // H(q)
    Eigen::MatrixXd inertia_derivative(const Eigen::VectorXd &q, int k) const;  // dH/dq_k
    Eigen::MatrixXd coriolis(const Eigen::VectorXd &q, const Eigen::VectorXd &dq) const;  // C(q, dq), tau = H ddq + C dq
    const std::vector<PlanarLink> &links() const { return links_; }

private:
    // centre of mass Jacobian of link k (2 x n) and its derivative wrt q_j
    Eigen::MatrixXd com_jacobian(const Eigen::VectorXd &q, int k) const;
    Eigen::MatrixXd com_jacobian_derivative(const Eigen::VectorXd &q, int k, int j) const;
    std::vector<PlanarLink> links_;
    Eigen::Vector2d base_;
    double offset_;
};

// A(phi) of eq. 3-26 for the planar task: rotation of x, y by phi, phi unchanged.
Eigen::Matrix3d planar_A(double phi);

}  // namespace tandem::narm
