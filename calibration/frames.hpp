// frames.hpp - the bus traffic a bench records, read from a candump -l
// capture or from the TANDEM_CAN channel of a Tandem LCM log. Nothing else
// of a log is read here but its TANDEM_PARAMS (the nominal values the
// controller ran with); the plant's truth never.
#pragma once

#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace tandem::calib {

// Bad or unusable input: the message says what and where; exit status 2.
struct InputError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

struct Frame {
    double t;  // s, as recorded (wall clock of a capture, simulated time of a log)
    uint32_t id;
    uint8_t dlc;
    uint8_t data[8];
};

struct Recording {
    std::vector<Frame> frames;
    std::map<std::string, double> params;  // from TANDEM_PARAMS, when the log has them
    std::string kind;                      // "candump" or "lcm"
    long unreadable = 0;                   // lines of a capture, or LCM frames, that could not be read
    long foreign = 0;                      // sound frames that are none of ours (extended ids, remote, error)
    bool truncated = false;                // an LCM log damaged somewhere (cut short, or corrupt)
    std::string damage;                    // ... where first, as one line
};

// A file by its content: an LCM log (its magic number) or a candump -l text
// capture ("(sec.usec) IFACE ID#HEX"; python-can's .log is the same format).
Recording read_recording(const std::string &path);

}  // namespace tandem::calib
