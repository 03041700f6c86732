// faults.hpp - the faults the HIL injects (fault.* parameters): a sensor
// node or a drive that stops sending, a bump on the payload. Every injected
// fault is an event with its time; the frames a stopped node no longer sends
// are withheld from the bus.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "params.hpp"
#include "plant.hpp"

extern "C" {
#include "hal_can.h"
}

namespace tandem {

class Faults {
public:
    explicit Faults(const Params &p);
    // At the start of cycle `cycle`: pulses on the plant, and an event for
    // every fault that begins now.
    void tick(int cycle, Plant &plant, const std::function<void(const std::string &)> &event);
    // Drop the frames stopped nodes no longer send; true when one of the
    // controller's inputs was withheld this cycle.
    bool filter(int cycle, std::vector<hal_can_frame_t> &frames) const;

private:
    int sensor_stop_, drive_stop_, drive_axis_, push_at_, push_end_;
    double push_force_, base_force_ = 0;
};

}  // namespace tandem
