// timing.hpp - the control period, from the DBC (SYNC's cycle time).
#pragma once

#include <cmath>
#include <cstdint>

extern "C" {
#include "tandem_proto.h"
}

namespace tandem {

constexpr double kPeriod = TANDEM_PROTO_SYNC_CYCLE_TIME_MS / 1000.0;        // s
constexpr int64_t kPeriodUs = TANDEM_PROTO_SYNC_CYCLE_TIME_MS * INT64_C(1000);  // us

// a duration (s) in control cycles, the nearest whole number
inline int cycles(double s) { return (int)std::lround(s / kPeriod); }

}  // namespace tandem
