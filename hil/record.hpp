// record.hpp - what a run leaves for judging: the plant's truth every cycle,
// what the controller said on the bus (its heartbeat's mode and fault, its
// replies), and what the HIL commanded. Nothing here comes from a host-only
// channel into the controller, so the same record judges a board on a bus.
#pragma once

#include <string>
#include <vector>

#include "params.hpp"
#include "plant.hpp"
#include "target.hpp"

namespace tandem {

struct Sample {
    double t;              // s, end of the cycle (when the cycle's command acts)
    Truth truth;
    bool command;          // the controller's DRIVE_CMD arrived this cycle
    int mode, fault;       // the controller's state and fault code, by its heartbeat
    bool drive_enabled[2];
    double sensed_defl[2], sensed_xm;  // the sensor readings the HIL put on the bus this cycle (m)
    // a rig's run (no truth): the sensor node's frame came this cycle, and said the payload is there
    bool sensors = true, present = true;
};

struct Record {
    const Params &p;
    std::vector<Sample> samples;
    int hold_cycle = -1;    // the heartbeat first said HOLD
    int action_cycle = -1;  // the scenario's action was sent (its first effect is in the next sample)
    double rest_x = 0;      // where the payload rested just before the action (truth)
    CommandedTarget target; // the target the HIL commanded and the controller accepted
    int fault_cycle = -1, drop_cycle = -1;
    std::vector<std::string> refusals;

    explicit Record(const Params &params) : p(params) {}
    int size() const { return (int)samples.size(); }
    // f(sample) over samples [from, to), clipped to the record
    template <class F>
    std::vector<double> slice(int from, int to, F f) const
    {
        std::vector<double> v;
        for (int i = from < 0 ? 0 : from; i < to && i < size(); ++i) {
            v.push_back(f(samples[i], i));
        }
        return v;
    }
};

}  // namespace tandem
