// nodes.hpp - the plant-side CAN nodes of the testbed: the two drives (with
// their command timeout) and the tip/payload sensor node, with seeded sensor
// noise and the resolution of each sensor.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "params.hpp"
#include "plant.hpp"

extern "C" {
#include "hal_can.h"
#include "tandem_proto.h"
}

namespace tandem {

// Gaussian noise from a seeded generator (Box-Muller on the raw 64-bit
// stream, so the numbers do not depend on the C++ library's distributions).
class Noise {
public:
    explicit Noise(uint64_t seed) : g_(seed) {}
    double normal();

private:
    std::mt19937_64 g_;
    bool have_ = false;
    double spare_ = 0;
};

// A frame of n bytes with identifier id.
hal_can_frame_t make_frame(uint32_t id, const uint8_t *buf, int n);

class PlantNodes {
public:
    PlantNodes(const Params &p, Plant &plant);

    // The feedback frames of `cycle` (drives, sensors; heartbeats at their rate).
    std::vector<hal_can_frame_t> sample(int cycle);

    // A command frame arrived this cycle (applied from the next cycle boundary).
    void command(const struct tandem_proto_drive_cmd_t &c);

    // Cycle boundary: the drives take the command that arrived, or count a
    // silent cycle and disable themselves after the timeout. Returns a bit
    // mask of the axes that timed out just now.
    int boundary();

    bool enabled(int i) const { return enabled_[i]; }
    // What the sensor node last put on the bus (m): both deflections, the payload position.
    double sensed_defl(int i) const { return sensed_[i]; }
    double sensed_xm() const { return sensed_[2]; }

private:
    Plant &plant_;
    Noise noise_;
    double period_, scale_, m_per_count_, defl_res_, defl_noise_, pos_res_, pos_noise_, limit_;
    int timeout_;
    long last_counts_[2] = {0, 0};
    uint8_t alive_[2] = {0, 0}, sens_alive_ = 0;
    bool enabled_[2] = {false, false}, timed_out_[2] = {false, false}, limited_[2] = {false, false};
    struct tandem_proto_drive_cmd_t pending_ {};
    bool have_pending_ = false;
    int silent_ = 0;
    double sensed_[3] = {0, 0, 0};
};

}  // namespace tandem
