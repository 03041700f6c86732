// target.hpp - the payload target as the HIL commanded it: where the payload
// rested when the scenario acted, plus every move and step the controller
// accepted. The HIL judges tracking against this, never against the target
// the controller reports of itself.
#pragma once

#include <vector>

extern "C" {
#include "ctl_traj.h"
}

namespace tandem {

struct TargetSample {
    double x, v, a;  // m, m/s, m/s^2
};

class CommandedTarget {
public:
    // The payload rests at x: the reference every commanded move starts from.
    void rest(double x);
    // A move by `distance` over `duration` with blends of `transition` at each
    // end (eq. 3-42), sent in `cycle`; it starts from where the target was then.
    void move(int cycle, double distance, double duration, double transition);
    // A step of the target by `distance`, sent in `cycle`.
    void step(int cycle, double distance);
    // The target at sample k of the run (time (k + 1) periods: the state
    // after cycle k, when the command computed in cycle k acts).
    TargetSample at(int k) const;
    // Where the target ends.
    double final_x() const;

private:
    struct Piece {
        int cycle;
        ctl_traj_t traj;
    };
    double rest_ = 0;
    std::vector<Piece> pieces_;
};

}  // namespace tandem
