// derive.hpp - scenario quantities from the physics of the testbed at hand,
// not from the defaults: each scenario.* (and fault.*) quantity left at 0 is
// derived from the parameters (the grasp's reserve, the noise floor, the
// travel, the friction limit); a .scn file or --set can still fix any of them.
// A kind derives what it uses (Kind::derive) with the pieces here; what every
// kind shares (the fault injector's push) is derived for all.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "params.hpp"

extern "C" {
#include "ctl_config.h"
}

namespace tandem {

class Kind;

// The controller's configuration from the run's parameters, as the firmware
// builds it (ctl_ctrl_configure, in the core's double build).
ctl_ctrl_config_t controller_config(const Params &p);

// The testbed as the controller's model and the sensors see it: what the
// derivations size their quantities against. The limits are the controller's
// own (its configuration and its pre-flight), not restated here.
struct Testbed {
    ctl_ctrl_config_t cfg;  // the controller's configuration on this run's parameters
    double M, K_pm, f_in, margin, k[2], sh_fb[2], defl_limit, noise_defl, noise_pos, resolution = 0;
    double W[2], fc[2];  // each arm's mass and Coulomb friction (model.*)
    double force_room;   // the drives' force: the current limit less the headroom kept

    explicit Testbed(const Params &p);
    // the largest force along the rail the grasp can take on its feedback
    // share with half of its reserve left: each pad keeps pushing by twice the
    // margin, each spring stays inside half of its deflection headroom
    double force_reserve() const;
    // the largest acceleration of the held payload with half of the grasp's
    // reserve left, at speeds up to v_max: half of what the controller's
    // pre-flight takes for ctl.law (ctl_accel_room)
    double accel_reserve(double v_max) const;
    // a step of the payload's target by d: the errors it makes stand 20 times
    // above the sensors' noise floor from d >= needed, and it stays inside half
    // of the springs' and the currents' headroom up to d <= cap
    void disturbance_bounds(const Params &p, double *needed, double *cap) const;
};

// One scenario's derivation: the run's parameters, its tolerances, the
// testbed, and what has been derived (each value with its reason) or refused.
class Derivation {
public:
    Derivation(Params &p, const std::map<std::string, double> &checks);
    Params &params() { return p_; }
    const Testbed &testbed() const { return t_; }
    double check(const std::string &key) const { return checks_.at(key); }
    // true where the run leaves `name` to be derived (at 0, not fixed by the .scn or --set)
    bool open(const std::string &name) const { return p_.get(name) == 0; }
    // `name`, where open, takes v (clamped into the schema), with the reason in the report
    void set(const std::string &name, double v, const std::string &why);
    // a note of a value derived another way (the reason in the report)
    void note(const std::string &line) { lines_.push_back(line); }
    // the scenario cannot be judged on this testbed, and why (the first reason stands)
    void refuse(const std::string &why);
    const std::vector<std::string> &lines() const { return lines_; }
    const std::string &refusal() const { return refusal_; }

private:
    Params &p_;
    const std::map<std::string, double> &checks_;
    const Testbed t_;
    std::vector<std::string> lines_;
    std::string refusal_;
};

struct Derived {
    std::vector<std::string> lines;  // one per value derived: "name = value: why"
    std::string refusal;             // not empty: the scenario's kind cannot be judged on this testbed, and why
};

// Fill in the derived quantities for a scenario of `kind` judged with
// `checks` (its .scn tolerances): the kind's own (Kind::derive), then those
// every kind shares.
Derived derive_scenario(Params &p, const Kind &kind, const std::map<std::string, double> &checks);

// The pieces kinds share:
// scenario.distance: 0.1 m, or what the travel allows
void derive_distance(Derivation &d);
// scenario.force: 2 N where the grasp's reserve allows, never more than 80 % of the press limit; where the
// kind judges the displacement it makes (judged), refused when that is not 20 times the position noise floor
void derive_force(Derivation &d, bool judged);
// scenario.disturbance: 1 mm, or more for errors 20x the noise floor, inside the headroom; refused where
// the headroom allows no such disturbance
void derive_disturbance(Derivation &d);
// a transport's tracking: refused where the payload's resolution through the arms is more than half of
// the tracking tolerance
void refuse_coarse_placement(Derivation &d);

// identify's moves: how far out (and back), 40 mm or a quarter of the travel
double identify_move(const Params &p);

}  // namespace tandem
