// replay.hpp - replay a run's controller inputs into a controller build.
#pragma once

#include <string>

namespace tandem {

struct ReplayOptions {
    std::string log, numeric = "float", firmware_dir, json;
    std::string key_path;  // the bus key the run had (auth.hpp; empty: the default file)
    std::string candump;  // a candump -l capture to replay instead of the log's frames (params still from log)
    std::string export_stream;  // write the controller's input stream (fw_replay.h) here instead of replaying
    bool export_applied = false;  // ... with the recorded applied currents fed to the observers
    bool expect_identical = false;
    double tolerance_pct = 0.5;  // of the current limit (full scale)
};

// Returns 0 when the replayed commands match (bit for bit with
// expect_identical, else within tolerance_pct of full scale), 1 otherwise,
// 2 for an unreadable log.
int replay_main(const ReplayOptions &o);

}  // namespace tandem
