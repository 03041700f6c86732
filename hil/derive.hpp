// derive.hpp - scenario quantities from the physics of the testbed at hand,
// not from the defaults: each scenario.* (and fault.*) quantity left at 0 is
// derived from the parameters (the grasp's reserve, the noise floor, the
// travel, the friction limit); a .scn file or --set can still fix any of them.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "params.hpp"

namespace tandem {

struct Derived {
    std::vector<std::string> lines;  // one per value derived: "name = value: why"
    std::string refusal;             // not empty: the scenario `kind` cannot be judged on this testbed, and why
};

// Fill in the derived quantities for a scenario of kind `kind` judged with
// `checks` (its .scn tolerances).
Derived derive_scenario(Params &p, const std::string &kind, const std::map<std::string, double> &checks);

// identify's moves: how far out (and back), 40 mm or a quarter of the travel
double identify_move(const Params &p);

}  // namespace tandem
