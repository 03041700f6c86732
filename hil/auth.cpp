#include "auth.hpp"

#include <stdexcept>

extern "C" {
#include "tandem_key.h"
#include "tandem_proto.h"
}

namespace tandem {

hal_can_frame_t host_cmd_frame(int opcode, int seq, int index, int32_t mantissa, int8_t exp10, int host)
{
    struct tandem_proto_host_cmd_t c {};
    c.opcode = (uint8_t)opcode;
    c.seq = (uint8_t)(seq & 0xF);
    c.index = (uint8_t)index;
    c.exp10 = exp10;
    c.mantissa = mantissa;
    c.host = (uint8_t)host;
    hal_can_frame_t f{};
    f.id = TANDEM_PROTO_HOST_CMD_FRAME_ID;
    f.dlc = (uint8_t)tandem_proto_host_cmd_pack(f.data, &c, sizeof f.data);
    return f;
}

BusKey load_bus_key(const std::string &given, bool create)
{
    BusKey k;
    char path[4096], err[4300];
    if (tandem_key_path(given.c_str(), path, sizeof path) != 0) {
        throw std::runtime_error("no place for the bus key: set TANDEM_KEY or HOME, or give --key FILE");
    }
    if (tandem_key_load(path, create, k.bytes.data(), err, sizeof err) != 0) {
        throw std::runtime_error(err);
    }
    k.path = path;
    return k;
}

uint32_t run_session(double seed)
{
    // a 64-bit mix of the seed (splitmix64's finaliser), 31 bits kept (port.h)
    uint64_t z = (uint64_t)seed + 0x9E3779B97F4A7C15ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return (uint32_t)(z ^ (z >> 31)) & 0x7FFFFFFFu;
}

FrameAuth::FrameAuth(const BusKey &key, uint32_t session) : session_(session & 0x7FFFFFFFu)
{
    tandem_mac_key_init(&key_, key.bytes.data());
}

hal_can_frame_t FrameAuth::mac_frame(const hal_can_frame_t &f, uint32_t mac_id, uint32_t fresh) const
{
    struct tandem_proto_host_cmd_mac_t m {};  // the three MAC frames share one layout
    m.fresh = fresh;
    m.mac = tandem_mac_frame(&key_, (uint16_t)f.id, f.data, f.dlc, session_, fresh);
    hal_can_frame_t out{};
    out.id = mac_id;
    out.dlc = (uint8_t)tandem_proto_host_cmd_mac_pack(out.data, &m, sizeof out.data);
    return out;
}

bool FrameAuth::checks(const hal_can_frame_t &f, const hal_can_frame_t &mac, uint32_t *fresh) const
{
    struct tandem_proto_host_cmd_mac_t m {};
    if (tandem_proto_host_cmd_mac_unpack(&m, mac.data, mac.dlc) != 0) {
        return false;
    }
    *fresh = m.fresh;
    return tandem_mac_frame(&key_, (uint16_t)f.id, f.data, f.dlc, session_, m.fresh) == m.mac;
}

}  // namespace tandem
