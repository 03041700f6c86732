#include "faults.hpp"

#include <algorithm>
#include <cmath>

#include "report.hpp"
#include "timing.hpp"

extern "C" {
#include "tandem_proto.h"
}

namespace tandem {

namespace {
int at_cycle(double s) { return s < 0 ? -1 : (int)std::lround(s / kPeriod); }
}  // namespace

Faults::Faults(const Params &p)
    : sensor_stop_(at_cycle(p.get("fault.sensor_stop_at"))), drive_stop_(at_cycle(p.get("fault.drive_stop_at"))),
      drive_axis_((int)p.get("fault.drive_stop_axis")), push_at_(at_cycle(p.get("fault.push_at"))),
      push_end_(push_at_ < 0 ? -1 : push_at_ + std::max(1, at_cycle(p.get("fault.push_duration")))),
      push_force_(p.get("fault.push_force"))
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
}

bool Faults::filter(int cycle, std::vector<hal_can_frame_t> &frames) const
{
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
                                    withheld = withheld || f.id == TANDEM_PROTO_SENSORS_FRAME_ID ||
                                               f.id == TANDEM_PROTO_DRIVE1_FB_FRAME_ID ||
                                               f.id == TANDEM_PROTO_DRIVE2_FB_FRAME_ID;
                                    return true;
                                }),
                 frames.end());
    return withheld;
}

}  // namespace tandem
