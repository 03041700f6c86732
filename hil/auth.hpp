// auth.hpp - the HIL's end of the authenticated host traffic (firmware/proto/tandem_mac.h,
// docs/protocol.md "Authenticated host traffic"): the bus key, the session of a run, and the checks of the
// controller's MAC frames.
#pragma once

#include <array>
#include <cstdint>
#include <string>

extern "C" {
#include "hal_can.h"
#include "tandem_mac.h"
}

namespace tandem {

struct BusKey {
    std::string path;
    std::array<uint8_t, TANDEM_MAC_KEY_LEN> bytes{};
};

// The key file (tandem_key.h's places; `given` first), created on first use when `create`; throws
// std::runtime_error with the path (never the key).
BusKey load_bus_key(const std::string &given, bool create);

// The session of a controller the HIL starts: a function of the run's seed, so that a seeded run's log is
// the same every time (and its replay can rebuild it). A frame recorded in one run of a seed can be replayed
// into another run of the same seed: docs/protocol.md says so.
uint32_t run_session(double seed);

// A HOST_CMD frame (tandem.dbc) as the host node `host` sends it: the run's commands and the external
// pre-flight's; its MAC frame follows (FrameAuth::mac_frame).
hal_can_frame_t host_cmd_frame(int opcode, int seq, int index, int32_t mantissa, int8_t exp10, int host);

// A frame followed by its MAC frame (HOST_REPLY, HB_CTRL from the controller; HOST_CMD from the HIL),
// under one key and session.
class FrameAuth {
public:
    FrameAuth(const BusKey &key, uint32_t session);
    uint32_t session() const { return session_; }
    // the MAC frame (mac_id) that follows frame f of freshness `fresh`
    hal_can_frame_t mac_frame(const hal_can_frame_t &f, uint32_t mac_id, uint32_t fresh) const;
    // whether mac (a MAC frame) authenticates f; its freshness in *fresh
    bool checks(const hal_can_frame_t &f, const hal_can_frame_t &mac, uint32_t *fresh) const;

private:
    tandem_mac_key_t key_;
    uint32_t session_;
};

}  // namespace tandem
