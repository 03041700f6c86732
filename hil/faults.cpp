#include "faults.hpp"

#include <algorithm>
#include <cmath>

#include "report.hpp"
#include "timing.hpp"

extern "C" {
#include "tandem_proto.h"
#include "tandem_proto_meta.h"
}

namespace tandem {

namespace {
int at_cycle(double s) { return s < 0 ? -1 : (int)std::lround(s / kPeriod); }

std::string proto_name(uint32_t id)
{
    switch (id) {
    case TANDEM_PROTO_SENSORS_FRAME_ID: return "SENSORS";
    case TANDEM_PROTO_DRIVE1_FB_FRAME_ID: return "DRIVE1_FB";
    case TANDEM_PROTO_DRIVE2_FB_FRAME_ID: return "DRIVE2_FB";
    case TANDEM_PROTO_DRIVE_CMD_FRAME_ID: return "DRIVE_CMD";
    default: return strf("frame 0x%03X", id);
    }
}
}  // namespace

Faults::Faults(const Params &p)
    : sensor_stop_(at_cycle(p.get("fault.sensor_stop_at"))), drive_stop_(at_cycle(p.get("fault.drive_stop_at"))),
      drive_axis_((int)p.get("fault.drive_stop_axis")), push_at_(at_cycle(p.get("fault.push_at"))),
      push_end_(push_at_ < 0 ? -1 : push_at_ + std::max(1, at_cycle(p.get("fault.push_duration")))),
      push_force_(p.get("fault.push_force")), loss_rate_(p.get("fault.loss_rate")),
      repeat_rate_(p.get("fault.repeat_rate")), corrupt_rate_(p.get("fault.corrupt_rate")),
      loss_id_((uint32_t)p.get("fault.loss_id")), burst_at_(at_cycle(p.get("fault.burst_at"))),
      burst_len_((int)p.get("fault.burst_cycles")), delay_rate_(p.get("fault.delay_rate")),
      reorder_rate_(p.get("fault.reorder_rate")), sensor_noise_(p.get("fault.sensor_noise")),
      drive_fault_(at_cycle(p.get("fault.drive_fault_at"))),
      rng_((uint64_t)p.get("plant.seed") * 0x9E3779B97F4A7C15ull + 0xFA17)  // its own stream: noise unchanged
{
}

void Faults::tick(int cycle, Plant &plant, const std::function<void(const std::string &)> &event)
{
    if (cycle == sensor_stop_) {
        event("the sensor node stops sending (fault.sensor_stop_at)");
    }
    if (cycle == drive_stop_) {
        event(strf("drive %d stops sending its feedback (fault.drive_stop_at)", drive_axis_));
    }
    if (cycle == push_at_) {
        base_force_ = plant.truth().f_ext;
        plant.set_external_force(base_force_ + push_force_);
        event(strf("a %.3g N bump on the payload for %d ms (fault.push_at)", push_force_, push_end_ - push_at_));
    }
    if (cycle == push_end_) {
        plant.set_external_force(base_force_);
    }
    if (cycle == drive_fault_) {
        event(strf("drive %d reports a fault from now on (fault.drive_fault_at)", drive_axis_));
    }
    if (cycle == burst_at_) {
        event(strf("a burst: %s lost for %d cycles (fault.burst_at)",
                   loss_id_ ? proto_name(loss_id_).c_str() : "every input of the controller", burst_len_));
    }
}

void Faults::add_noise(hal_can_frame_t &f)
{
    struct tandem_proto_sensors_t s;
    if (tandem_proto_sensors_unpack(&s, f.data, f.dlc) != 0) {
        return;
    }
    std::normal_distribution<double> n(0.0, sensor_noise_);  // metres, in each signal's steps below
    auto noisy = [&](long raw, double scale, long lo, long hi) {
        return std::clamp(raw + std::lround(n(rng_) / scale), lo, hi);
    };
    s.defl1 = (int16_t)noisy(s.defl1, TANDEM_PROTO_SENSORS_DEFL1_SCALE, INT16_MIN, INT16_MAX);
    s.defl2 = (int16_t)noisy(s.defl2, TANDEM_PROTO_SENSORS_DEFL2_SCALE, INT16_MIN, INT16_MAX);
    s.payload_pos = (int32_t)noisy(s.payload_pos, TANDEM_PROTO_SENSORS_PAYLOAD_POS_SCALE, -(1L << 19), (1L << 19) - 1);
    tandem_proto_sensors_pack(f.data, &s, 8);
}

bool Faults::command_lost(int cycle, const Note &note)
{
    const uint32_t id = TANDEM_PROTO_DRIVE_CMD_FRAME_ID;
    if ((applies(id) && hit(loss_rate_)) || (loss_id_ == id && in_burst(cycle))) {
        ++lost_;
        note("DRIVE_CMD lost: the drives keep the last command");
        return true;
    }
    if (hit(corrupt_rate_)) {
        ++corrupted_;  // CAN's own answer: every receiver's CRC fails, an error frame, the sender sends again
        note("DRIVE_CMD corrupted on the wire: CRC error, error frame, sent again (the retransmission arrives)");
    }
    return false;
}

bool Faults::filter(int cycle, std::vector<hal_can_frame_t> &frames, const Note &note)
{
    const auto input = [](uint32_t id) {
        return id == TANDEM_PROTO_SENSORS_FRAME_ID || id == TANDEM_PROTO_DRIVE1_FB_FRAME_ID ||
               id == TANDEM_PROTO_DRIVE2_FB_FRAME_ID;
    };
    bool withheld = false;
    auto stopped = [&](uint32_t id) {
        if (sensor_stop_ >= 0 && cycle >= sensor_stop_ &&
            (id == TANDEM_PROTO_SENSORS_FRAME_ID || id == TANDEM_PROTO_HB_SENSORS_FRAME_ID)) {
            return true;
        }
        const uint32_t fb = drive_axis_ == 1 ? TANDEM_PROTO_DRIVE1_FB_FRAME_ID : TANDEM_PROTO_DRIVE2_FB_FRAME_ID;
        const uint32_t hb = drive_axis_ == 1 ? TANDEM_PROTO_HB_DRIVE1_FRAME_ID : TANDEM_PROTO_HB_DRIVE2_FRAME_ID;
        return drive_stop_ >= 0 && cycle >= drive_stop_ && (id == fb || id == hb);
    };
    frames.erase(std::remove_if(frames.begin(), frames.end(),
                                [&](const hal_can_frame_t &f) {
                                    if (!stopped(f.id)) {
                                        return false;
                                    }
                                    withheld = withheld || input(f.id);
                                    return true;
                                }),
                 frames.end());
    // the bus's faults, on the inputs that are sent (drawn in the frames' order: the same seed, the same faults)
    std::vector<hal_can_frame_t> out;
    out.swap(delayed_);  // last cycle's delayed frames come first, after this cycle's SYNC: stale now
    for (const auto &f : frames) {
        if (!input(f.id)) {
            out.push_back(f);
            continue;
        }
        const std::string name = proto_name(f.id);
        hal_can_frame_t g = f;
        if (drive_fault_ >= 0 && cycle >= drive_fault_ &&
            f.id == (drive_axis_ == 1 ? TANDEM_PROTO_DRIVE1_FB_FRAME_ID : TANDEM_PROTO_DRIVE2_FB_FRAME_ID)) {
            g.data[6] |= 0x80u;  // the fault bit (DRIVE1_FB/DRIVE2_FB fault: bit 55)
        }
        if (sensor_noise_ > 0 && f.id == TANDEM_PROTO_SENSORS_FRAME_ID) {
            add_noise(g);
        }
        const auto prev = last_.find(f.id);
        const bool had_prev = prev != last_.end();
        const hal_can_frame_t before = had_prev ? prev->second : f;
        last_[f.id] = g;
        if ((applies(f.id) && hit(loss_rate_)) || (applies(f.id) && in_burst(cycle))) {
            ++lost_;
            withheld = true;
            note(name + " lost");
        } else if (hit(corrupt_rate_)) {
            ++corrupted_;  // every receiver's CRC fails, an error frame, the node sends it again within the cycle
            out.push_back(g);
            note(name + " corrupted on the wire: CRC error, error frame, sent again (the retransmission arrives)");
        } else if (had_prev && hit(repeat_rate_)) {
            ++repeated_;
            withheld = true;  // this cycle's own frame does not come
            out.push_back(before);
            note(name + " repeated: last cycle's frame again instead of this one's");
        } else if (hit(delay_rate_)) {
            ++delayed_count_;
            withheld = true;
            delayed_.push_back(g);
            note(name + " delayed past the cycle's deadline: it comes in the next cycle");
        } else {
            out.push_back(g);
        }
    }
    if (hit(reorder_rate_)) {
        std::reverse(out.begin(), out.end());
        note("this cycle's inputs in reverse order");
    }
    frames.swap(out);
    return withheld;
}

}  // namespace tandem
