// telemetry.hpp - a run's LCM log: the parameters, events, every CAN frame,
// the plant's truth and (where the controller offers it) its debug trace.
// Every message carries simulated time, so lock-step runs repeat byte for byte.
#pragma once

#include <string>

#include "lcm_log.hpp"
#include "params.hpp"
#include "plant.hpp"

extern "C" {
#include "fw_trace.h"
#include "hal_can.h"
}

namespace tandem {

class RunLog {
public:
    RunLog(const std::string &path, const std::string &live_url) : log_(path, live_url) {}
    void params(const Params &p);
    void event(int64_t utime, const std::string &kind, const std::string &text);
    // dir 0: sent by the HIL (plant nodes, host); 1: from the controller
    void frame(int64_t utime, const hal_can_frame_t &f, int dir);
    void truth(int64_t utime, int cycle, const Truth &t, bool drive1_enabled, bool drive2_enabled);
    // the controller's debug trace (TANDEM_CTL): logged, never judged
    void trace(int64_t utime, const fw_trace_t &tr);
    // the log written whole (flushed, synced), or what was lost (LcmLog::finish)
    const std::string &finish() { return log_.finish(); }

private:
    LcmLog log_;
};

}  // namespace tandem
