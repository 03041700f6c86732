// plant.hpp - the two-axis spring testbed (docs/testbed.md) on ODE.
//
// x along the rail (right positive), z up, gravity -z. Each axis is a carriage
// (mass m_c + J_m/r^2, the screw's reflected rotor inertia) moving along the
// rail, which the plant integrates itself with the motor, viscous friction and
// Coulomb friction at the velocity level (stiction as a constraint would give
// it); ODE carries the rest. A pad on a slider along x is pushed by the tip
// spring (k_i, c_i, end stops at the travel) between it and its carriage. The payload is a free box held only by friction contacts with
// the pads (dContactApprox1, so mu is a coefficient), standing on a removable
// stand at first, with a catch tray below and the fixture wall at wall_x.
#pragma once

#include <ode/ode.h>

#include <array>
#include <string>
#include <vector>

#include "params.hpp"

namespace tandem {

struct Truth {
    double x_m, v_m, z_m;
    std::array<double, 2> x, v;      // hand coordinates x_i (zero deflection <=> x_i = x_m)
    std::array<double, 2> defl;      // x_i - x_m as the spring sees it
    std::array<double, 2> f;         // spring force on the payload side
    std::array<double, 2> n;         // pad normal forces from contact feedback
    std::array<double, 2> current;   // motor currents
    double f_wall, f_ext;
    bool dropped, present;
};

class Plant {
public:
    explicit Plant(const Params &p);
    ~Plant();
    Plant(const Plant &) = delete;
    Plant &operator=(const Plant &) = delete;

    // Current set-points held over the next period (the drive clamps them).
    void command(int axis, double amps, bool enabled);
    // Advance one control period.
    void step(double period);
    void remove_stand();
    void restore_stand();  // the support back under the payload (tandem_hil plant: the operator's hand)
    void set_external_force(double f) { f_ext_ = f; }
    // The pads' friction coefficient from now on (contamination).
    void set_pad_friction(double mu) { mu_ = mu; }
    Truth truth() const;
    double time() const { return t_; }
    // ODE's own messages during this plant's run (its solver's complaints), and the first
    long solver_messages() const;
    std::string first_solver_message() const;

private:
    struct Contact {
        dGeomID a, b;
        int pad;  // 0/1 for pad contacts, -1 otherwise
    };
    void collide(dGeomID a, dGeomID b, int pad);
    void substep(double h);

    dWorldID world_;
    dJointGroupID contacts_;
    dBodyID pad_[2], payload_;
    dGeomID pad_geom_[2], payload_geom_, stand_geom_, tray_geom_;
    dJointID pad_slider_[2];
    double car_x_[2], car_v_[2], W_;  // the carriages along the rail (the plant integrates them)
    std::vector<dJointFeedback> feedback_;
    std::vector<int> feedback_pad_;
    std::array<double, 2> normal_{}, i_cmd_{}, i_{}, i_avg_{};
    std::array<bool, 2> enabled_{};
    double offset_[2];  // hand coordinate = carriage x + offset
    double L0_, pad_t_, width_, pad_h_, payload_h_;
    double k_[2], c_[2], travel_, fc_, b_, kt_over_r_, i_limit_, tau_i_;
    double wall_x_, wall_k_, wall_c_, mu_, f_ext_ = 0, f_wall_ = 0;
    int substeps_;
    long solver_messages_at_start_ = 0;
    bool stand_ = true;
    double t_ = 0;
};

}  // namespace tandem
