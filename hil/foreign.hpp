// foreign.hpp - the frames on the bus that no node of the run sent. On a hub
// or a SocketCAN bus the HIL never hears its own frames, so any frame it
// receives with an id the plant side or the host sends (SYNC, the drives'
// and sensors' frames and heartbeats, HOST_CMD, UDS requests), or with an
// id the DBC does not know, came from someone else: a stray tool, a second
// HIL, an orphaned firmware. A DRIVE_CMD is the controller's only if it
// answers this cycle's SYNC and is the first to: the drives obey no other,
// and a second one answering the same SYNC is a second controller.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>

extern "C" {
#include "hal_can.h"
}

namespace tandem {

// What a DRIVE_CMD is to the cycle whose SYNC counter is `sync`: this cycle's command (its alive the
// counter's low 4 bits and its end-to-end check over the whole counter holding: tandem_e2e.h), a late
// one of the controller's (it holds for one of the `since` counters before: those not answered yet),
// or someone else's. sync < 0: any is kThis.
enum class Answer { kThis, kLate, kForeign };
Answer answers(const hal_can_frame_t &f, int sync, int since = 1);

class ForeignFrames {
public:
    using Note = std::function<void(const std::string &)>;
    // a new cycle: no DRIVE_CMD taken yet
    void cycle_starts() { command_taken_ = false; }
    // whether frame f, received from the bus in a cycle whose SYNC counter is `sync`, is the controller's
    // command for the drives; a foreign frame is counted and noted (the first of each kind on `alarm`)
    bool classify(const hal_can_frame_t &f, uint8_t sync, const Note &note, const Note &alarm);
    // {what: count} of the frames no node of the run sent
    const std::map<std::string, long> &counts() const { return counts_; }
    // a frame no node of the run sent, told by what it says (a reply to no command of the HIL's)
    void foreign(const std::string &what, const Note &note, const Note &alarm);

private:
    bool command_taken_ = false;
    int last_sync_ = -1;  // the counter of the last cycle whose command was taken
    std::map<std::string, long> counts_;
};

}  // namespace tandem
