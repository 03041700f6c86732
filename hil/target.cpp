#include "target.hpp"

#include "timing.hpp"

namespace tandem {

void CommandedTarget::rest(double x)
{
    rest_ = x;
    pieces_.clear();
}

void CommandedTarget::move(int cycle, double distance, double duration, double transition)
{
    Piece p{cycle, {}};
    ctl_traj_plan_move(&p.traj, final_x(), distance, duration, transition); /* eq. 3-42 */
    pieces_.push_back(p);
}

void CommandedTarget::step(int cycle, double distance)
{
    Piece p{cycle, {}};
    ctl_traj_hold(&p.traj, final_x() + distance);
    pieces_.push_back(p);
}

TargetSample CommandedTarget::at(int k) const
{
    // the latest command sent at or before cycle k governs
    const Piece *gov = nullptr;
    for (const auto &p : pieces_) {
        if (p.cycle <= k) {
            gov = &p;
        }
    }
    if (!gov) {
        return {rest_, 0, 0};
    }
    ctl_traj_sample_t s;
    ctl_traj_eval(&gov->traj, (k + 1 - gov->cycle) * kPeriod, &s);
    return {s.x, s.v, s.a};
}

double CommandedTarget::final_x() const { return pieces_.empty() ? rest_ : pieces_.back().traj.x_end; }

}  // namespace tandem
