// foreign.hpp - the frames on the bus that no node of the run sent. On a hub
// or a SocketCAN bus the HIL never hears its own frames, so any frame it
// receives with an id the plant side or the host sends (SYNC, the drives'
// and sensors' frames and heartbeats, HOST_CMD, UDS requests), or with an
// id the DBC does not know, came from someone else: a stray tool, a second
// HIL, an orphaned firmware. A DRIVE_CMD is the controller's only if it
// answers this cycle's SYNC and is the first to: the drives obey no other,
// and a second one answering the same SYNC, in its cycle or later, is a
// second node sending drive commands (the first may have been its too).
#pragma once

#include <bitset>
#include <cstdint>
#include <functional>
#include <map>
#include <string>

extern "C" {
#include "hal_can.h"
}

namespace tandem {

// What each DRIVE_CMD is, in the order they come, to the SYNCs the run sent: this cycle's command (its
// alive the counter's low 4 bits and its end-to-end check over the whole counter holding: tandem_e2e.h, the
// first for that SYNC), a late one of the controller's (it holds for a SYNC after the last whose command was
// taken, the first for that SYNC), a second command for a SYNC that already had one (its check is anyone's
// who reads the SYNC: another node sends drive commands), or one that fits no SYNC. The link (which waits for
// the command) and the foreign-frame report keep one each, fed the same frames.
class CommandOrder {
public:
    enum class Is { kThis, kLate, kSecond, kFailing };
    // a cycle with SYNC counter `sync` begins (its counter's earlier use, 256 cycles ago, forgotten)
    void cycle_starts(int sync)
    {
        if (sync >= 0) {
            answered_.reset((size_t)(sync & 0xFF));
        }
    }
    // what f is in the cycle of SYNC counter `sync` (-1: unknown, any is this cycle's), and noted
    Is see(const hal_can_frame_t &f, int sync);

private:
    std::bitset<256> answered_;  // the SYNCs a command has answered (taken, or late)
    int last_taken_ = -1;        // the counter of the last cycle whose command was taken
};

class ForeignFrames {
public:
    // what a DRIVE_CMD is called that answers a SYNC whose command the drives had already taken
    static constexpr const char *kSecondCommand = "a second DRIVE_CMD for a SYNC whose command the drives took";
    using Note = std::function<void(const std::string &)>;
    // a new cycle, of SYNC counter `sync`
    void cycle_starts(int sync) { order_.cycle_starts(sync); }
    // whether frame f, received from the bus in a cycle whose SYNC counter is `sync`, is the controller's
    // command for the drives; a foreign frame is counted and noted (the first of each kind on `alarm`)
    bool classify(const hal_can_frame_t &f, uint8_t sync, const Note &note, const Note &alarm);
    // {what: count} of the frames no node of the run sent
    const std::map<std::string, long> &counts() const { return counts_; }
    // a frame no node of the run sent, told by what it says (a reply to no command of the HIL's)
    void foreign(const std::string &what, const Note &note, const Note &alarm);

private:
    CommandOrder order_;
    std::map<std::string, long> counts_;
};

}  // namespace tandem
