// planar_sim.hpp - the thesis's planar two-arm simulation (3.7): two 3-DOF
// arms with tip springs K1, K2 hold one object under the elastic cooperative
// law (3.6), with the parameters of Tables 3.2-3.7.
//
// Readings where the thesis is silent or garbled (docs/errata.md):
//  - arm 2's base is at (0.1, 0) with its hand turned by pi (Table 3.4 pose);
//  - Table 3.4's joint angles are 3pi/4, -pi/2, -pi/4 and pi/4, pi/2, pi/4
//    (printed rounded to 2.36, 1.57, 0.785; with the rounded values the hands
//    do not meet the object's frame);
//  - Sim I: the object starts 10 mm, 10 mm, 0.1 rad off its target (Table 3.5
//    rounds 0.434 to 0.43 and 0.424 to 0.42), the arms at rest at the target;
//  - "0.1 m in 1 s with 0.2 s transitions": rest to rest in 1.0 s, each blend
//    0.2 s long (2T of eq. 3-42);
//  - Sim IV: one run per direction (10 N, 10 N, 0.1 N m), Table 3.7 gains;
//  - the object's acceleration is measured ideally (from its motion), not
//    derived from the spring forces, which would leave the external force out.
#pragma once

#include <Eigen/Dense>

#include <vector>

#include "planar.hpp"
extern "C" {
#include "ctl_traj.h"
}

namespace tandem::planar_sim {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using Eigen::VectorXd;

struct Config {
    Matrix3d K[2], M, kpmd, kvmd, kpd, kvd;
    double dt = 1e-4;
};

// Tables 3.2 and 3.3 (Sim I-III) or 3.7 (sim4 = true, Sim IV).
Config table_config(bool sim4);

// Table 3.2: l, g, m, I of links 1..3 (the same for both arms).
std::vector<narm::PlanarLink> table_links();

// x, y, phi targets: one jerk-continuous move per direction (eq. 3-42, via the core's double build)
struct Target {
    ctl_traj_t tr[3];
    void hold(const Vector3d &x)
    {
        for (int k = 0; k < 3; ++k) {
            ctl_traj_hold(&tr[k], x(k));
        }
    }
    void move(const Vector3d &x0, const Vector3d &d, double duration, double transition)
    {
        for (int k = 0; k < 3; ++k) {
            ctl_traj_plan_move(&tr[k], x0(k), d(k), duration, transition);
        }
    }
    void eval(double t, Vector3d &x, Vector3d &v, Vector3d &a, Vector3d &j, Vector3d &s) const
    {
        for (int k = 0; k < 3; ++k) {
            ctl_traj_sample_t q;
            ctl_traj_eval(&tr[k], t, &q);
            x(k) = q.x;
            v(k) = q.v;
            a(k) = q.a;
            j(k) = q.j;
            s(k) = q.s;
        }
    }
};

struct State {
    VectorXd q[2], dq[2];
    Vector3d X, dX;
};

struct Outputs {
    Vector3d xd[2], x[2], e_obj, de_obj, de_arm[2], xmd, F[2];
    VectorXd tau[2];
};

class Sim {
public:
    Sim(const Config &c, const Target &tg);
    const narm::PlanarArm &arm(int i) const { return arm_[i]; }
    Vector3d f_ext = Vector3d::Zero();

    // spring force on the object from arm i: F_i = A K_i A^T (x_i - x_m)  (3.6.1)
    Vector3d spring(const State &s, int i, Vector3d *dF = nullptr) const;
    // the control law (3-27..3-41) at state s and time t; fills o
    void control(const State &s, double t, Outputs &o) const;
    // state derivative: arms H q'' + C q' = tau - J^T F_i, object M x'' = sum F_i + F_ext
    void deriv(const State &s, double t, State &d) const;
    void rk4(State &s, double t, double h) const;

private:
    Config c_;
    const Target &tg_;
    std::vector<narm::PlanarArm> arm_;
};

struct Record {
    std::vector<double> t;
    std::vector<Vector3d> e_obj, de_obj, e_arm[2], de_arm[2], xmd, xm, x[2], defl[2];
    std::vector<double> phi;
};

// Table 3.4's pose (joint angles exact), the object at X0, everything at rest.
State initial_state(const Vector3d &X0);

// Run for T seconds at 0.1 ms (RK4), recording every 1 ms; from t_force on a
// constant external force acts on the object.
Record run(Sim &sim, State s, double T, double t_force = -1, Vector3d force = Vector3d::Zero());

}  // namespace tandem::planar_sim
