// app_auth.hpp - a host's end of the authenticated host traffic (firmware/proto/tandem_mac.h) for the
// node's unit tests: the test key and session a node is started with, and a HOST_CMD sent with its MAC.
#pragma once

#include <cstdint>
#include <vector>

extern "C" {
#include "fw_app.h"
#include "tandem_mac.h"
#include "tandem_proto.h"
}

namespace app_auth {

inline const uint8_t *key()
{
    static const uint8_t k[16] = {0x54, 0x61, 0x6e, 0x64, 0x65, 0x6d, 0x20, 0x74,
                                  0x65, 0x73, 0x74, 0x20, 0x6b, 0x65, 0x79, 0x21};
    return k;
}
constexpr uint32_t kSession = 0x1234567;

// hooks with the test key and session
inline fw_hooks_t hooks(void (*send)(void *, const hal_can_frame_t *))
{
    fw_hooks_t h{};
    h.send = send;
    h.key = key();
    h.session = kSession;
    return h;
}

// the MAC frame (id mac_id) a keyed sender puts after f: of freshness `fresh`, in `session`
inline hal_can_frame_t mac_frame(const hal_can_frame_t &f, uint32_t mac_id, uint32_t fresh,
                                 uint32_t session = kSession, const uint8_t *k = key())
{
    tandem_mac_key_t mk;
    tandem_mac_key_init(&mk, k);
    struct tandem_proto_host_cmd_mac_t m = {fresh, tandem_mac_frame(&mk, (uint16_t)f.id, f.data, f.dlc, session, fresh)};
    hal_can_frame_t out{mac_id, 8, {}};
    tandem_proto_host_cmd_mac_pack(out.data, &m, 8);
    return out;
}

inline hal_can_frame_t cmd_frame(const tandem_proto_host_cmd_t &c)
{
    hal_can_frame_t f{TANDEM_PROTO_HOST_CMD_FRAME_ID, TANDEM_PROTO_HOST_CMD_LENGTH, {}};
    tandem_proto_host_cmd_pack(f.data, &c, 8);
    return f;
}

// a HOST_CMD and its HOST_CMD_MAC into the node
inline void send(fw_app_t &app, const tandem_proto_host_cmd_t &c, uint32_t fresh)
{
    const hal_can_frame_t f = cmd_frame(c), m = mac_frame(f, TANDEM_PROTO_HOST_CMD_MAC_FRAME_ID, fresh);
    fw_app_on_frame(&app, &f);
    fw_app_on_frame(&app, &m);
}

// the replies among frames a node sent
inline std::vector<tandem_proto_host_reply_t> replies(const std::vector<hal_can_frame_t> &sent)
{
    std::vector<tandem_proto_host_reply_t> out;
    for (const auto &s : sent) {
        tandem_proto_host_reply_t r;
        if (s.id == TANDEM_PROTO_HOST_REPLY_FRAME_ID && tandem_proto_host_reply_unpack(&r, s.data, s.dlc) == 0) {
            out.push_back(r);
        }
    }
    return out;
}

}  // namespace app_auth
