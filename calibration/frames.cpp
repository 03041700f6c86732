#include "frames.hpp"

#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>

#include <sys/stat.h>

#include <lcm/lcm.h>

#include "tandem/can_frame_t.hpp"
#include "tandem/params_t.hpp"

extern "C" {
#include "lcm_read.hpp"
#include "socketcand_text.h"
}

namespace tandem::calib {
namespace {

bool is_lcm(const std::string &path)
{
    std::ifstream f(path, std::ios::binary);
    unsigned char m[4] = {};
    f.read(reinterpret_cast<char *>(m), 4);
    return f.gcount() == 4 && m[0] == 0xED && m[1] == 0xA1 && m[2] == 0xDA && m[3] == 0x01;  // LCM log magic
}

int hex(char c) { return socketcand_hex_digit(c); }

// "(1700000000.123456) vcan0 181#0011223344556677"
// a candump -l line: kFrame (into f), kForeign (a sound frame that is none of ours: an extended id, a
// remote or an error frame, CAN FD), or kUnreadable
enum LineKind { kFrame, kForeign, kUnreadable };

LineKind parse_candump(const std::string &line, Frame &f)
{
    double t;
    char iface[32], rest[160];
    if (std::sscanf(line.c_str(), " (%lf) %31s %159s", &t, iface, rest) != 3) {
        return kUnreadable;
    }
    const char *hash = std::strchr(rest, '#');
    if (!hash || hash == rest) {
        return kUnreadable;
    }
    for (const char *p = rest; p < hash; ++p) {
        if (hex(*p) < 0) {
            return kUnreadable;
        }
    }
    if (hash - rest != 3 || hash[1] == 'R' || hash[1] == '#') {
        return kForeign;  // an extended id (8 digits, error frames among them), a remote frame, CAN FD
    }
    unsigned id = 0;
    for (const char *p = rest; p < hash; ++p) {
        id = id * 16 + (unsigned)hex(*p);
    }
    const char *d = hash + 1;
    const size_t n = std::strlen(d);
    if (n % 2 || n > 16) {
        return kUnreadable;
    }
    f.t = t;
    f.id = id;
    f.dlc = (uint8_t)(n / 2);
    std::memset(f.data, 0, 8);
    for (size_t i = 0; i < n / 2; ++i) {
        const int hi = hex(d[2 * i]), lo = hex(d[2 * i + 1]);
        if (hi < 0 || lo < 0) {
            return kUnreadable;
        }
        f.data[i] = (uint8_t)(hi * 16 + lo);
    }
    return kFrame;
}

Recording read_candump(const std::string &path)
{
    std::ifstream in(path);
    Recording r;
    r.kind = "candump";
    std::string line;
    while (std::getline(in, line)) {
        if (line.empty() || line[0] == '#') {
            continue;
        }
        Frame f;
        switch (parse_candump(line, f)) {
        case kFrame: r.frames.push_back(f); break;
        case kForeign: ++r.foreign; break;
        case kUnreadable: ++r.unreadable; break;
        }
    }
    return r;
}

Recording read_lcm(const std::string &path)
{
    std::unique_ptr<LcmLogReader> log;
    try {
        log = std::make_unique<LcmLogReader>(path);
    } catch (const std::runtime_error &e) {
        throw InputError(std::string("the LCM log: ") + e.what());
    }
    Recording r;
    r.kind = "lcm";
    long events = 0;
    // liblcm trusts an event's lengths (a corrupt one makes it allocate 2 GiB,
    // or crash): host/lcm_read checks each header against the file
    for (LcmEvent e; log->next(e);) {
        ++events;
        const std::string &ch = e.channel;
        if (ch == "TANDEM_CAN") {
            tandem::can_frame_t m;
            if (m.decode(e.data, 0, (int)e.size) > 0 && m.dlc >= 0 && m.dlc <= 8) {
                Frame f;
                f.t = (double)m.utime * 1e-6;
                f.id = (uint32_t)m.id;
                f.dlc = (uint8_t)m.dlc;
                std::memcpy(f.data, m.data, 8);
                r.frames.push_back(f);
            } else {
                ++r.unreadable;
            }
        } else if (ch == "TANDEM_PARAMS") {
            tandem::params_t m;
            if (m.decode(e.data, 0, (int)e.size) > 0) {
                for (int i = 0; i < m.n; ++i) {
                    r.params[m.names[i]] = m.values[i];
                }
            }
        }
    }
    r.truncated = !log->damage().empty();  // cut short or corrupt somewhere
    r.damage = log->damage_line();
    if (events == 0) {
        throw InputError("'" + path + "' is an LCM log with no readable event in it (truncated or corrupt?)");
    }
    return r;
}

}  // namespace

namespace {
bool is_dir(const std::string &path)
{
    struct stat st;
    return ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}
}  // namespace

Recording read_recording(const std::string &path)
{
    if (is_dir(path)) {
        throw InputError("'" + path + "' is a directory: give a log or a capture file");
    }
    std::ifstream probe(path);
    if (!probe) {
        throw InputError("cannot read '" + path + "'");
    }
    probe.seekg(0, std::ios::end);
    if (probe.tellg() <= 0) {
        throw InputError("'" + path + "' is empty");
    }
    Recording r = is_lcm(path) ? read_lcm(path) : read_candump(path);
    if (r.frames.empty()) {
        throw InputError("'" + path + "' holds no CAN frames: neither a candump -l capture nor a Tandem LCM log with "
                         "a TANDEM_CAN channel");
    }
    return r;
}

}  // namespace tandem::calib
