// faults.hpp - the faults the HIL injects (fault.* parameters): a sensor
// node or a drive that stops sending, a bump on the payload, and the bus's
// own faults: frames lost at random or in a burst (per frame type), a stale
// frame repeated, a frame corrupted on the wire (on CAN every receiver's CRC
// catches it, an error frame follows and the sender sends it again), a frame delayed past its cycle, a cycle's inputs
// reordered, extra sensor noise, a drive that reports a fault. Every injected fault is an event with its time;
// the frames a stopped node no longer sends are withheld from the bus.
#pragma once

#include <functional>
#include <map>
#include <random>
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
    using Note = std::function<void(const std::string &)>;
    // The controller's inputs of this cycle as the bus delivers them: the
    // frames stopped nodes no longer send taken out, the lost and corrupted
    // ones too, stale copies put in; `note` logs each injection. True when
    // one of the controller's inputs did not arrive this cycle.
    bool filter(int cycle, std::vector<hal_can_frame_t> &frames, const Note &note);
    // Whether the controller's command of this cycle is lost on its way to the drives (they keep the last).
    bool command_lost(int cycle, const Note &note);
    long lost() const { return lost_; }
    long repeated() const { return repeated_; }
    long corrupted() const { return corrupted_; }

private:
    bool hit(double rate) { return rate > 0 && std::uniform_real_distribution<double>(0, 1)(rng_) < rate; }
    bool applies(uint32_t id) const { return loss_id_ == 0 || loss_id_ == id; }
    bool in_burst(int cycle) const { return burst_at_ >= 0 && cycle >= burst_at_ && cycle < burst_at_ + burst_len_; }
    int sensor_stop_, drive_stop_, drive_axis_, push_at_, push_end_;
    double push_force_, base_force_ = 0;
    double loss_rate_, repeat_rate_, corrupt_rate_;
    uint32_t loss_id_;
    int burst_at_, burst_len_;
    double delay_rate_, reorder_rate_, sensor_noise_;
    int drive_fault_;
    std::vector<hal_can_frame_t> delayed_;  // frames held past their cycle: they come at the start of the next
    std::mt19937_64 rng_;
    std::map<uint32_t, hal_can_frame_t> last_;  // each input's frame of the cycle before
    long lost_ = 0, repeated_ = 0, corrupted_ = 0, delayed_count_ = 0;
    void add_noise(hal_can_frame_t &f);
};

}  // namespace tandem
