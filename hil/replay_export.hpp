// replay_export.hpp - a run's controller inputs as a target replay stream.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "auth.hpp"
#include "hal_can.h"
#include "tandem_proto.h"

namespace tandem {

struct ReplayCycle {
    std::vector<hal_can_frame_t> in;  // frames to the controller, in bus order
    bool have_cmd = false;
    tandem_proto_drive_cmd_t cmd{};   // the command the run recorded
};

// Writes the stream of firmware/app/fw_replay.h (with the key and session given, mode 600); 0, or 2 with a
// message.
int export_stream(const std::string &path, const std::vector<std::pair<std::string, std::string>> &params,
                  const std::vector<ReplayCycle> &cycles, bool applied, const BusKey &key, uint32_t session);

}  // namespace tandem
