// tandem_hil replay: feed the frames a run sent to the controller (from its LCM
// log) into a controller build in this process and compare the command frames
// it answers with against the ones the log recorded.
#include "replay.hpp"

#include "cli.hpp"


#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "cli.hpp"
#include "lcm_read.hpp"
#include "link.hpp"
#include "replay_export.hpp"
#include "tandem/can_frame_t.hpp"
#include "tandem/params_t.hpp"
#include "tandem_proto.h"
#include "tandem_proto_meta.h"

namespace tandem {

// the controller build under test, in this process, with the recorded parameters
// (the key the run had, and the session it gave its controller: auth.hpp)
static std::unique_ptr<Link> replay_controller(const ReplayOptions &o, const std::string &params_text,
                                               const BusKey &key, uint32_t session)
{
    const ParamsHandoff params("tandem_replay_params", params_text);
    LinkOptions lo{"inproc", o.numeric, o.firmware_dir, params.path(), false, &key, session};
    std::unique_ptr<Link> link = open_link(lo);
    link->wait_boot(0);
    return link;
}

// A candump -l capture: "(sec.usec) IFACE ID#HEX". Frames the plant side sends
// go into the controller in capture order; at each DRIVE_CMD in the capture the
// controller's own latest command is compared with it.
static int replay_candump(const ReplayOptions &o, const std::string &params_text, const BusKey &key,
                          uint32_t session)
{
    std::ifstream f(o.candump);
    if (!f) {
        std::fprintf(stderr, "tandem_hil replay: cannot read '%s'\n", o.candump.c_str());
        return 2;
    }
    if (params_text.empty()) {
        std::fprintf(stderr, "tandem_hil replay: '%s' holds no TANDEM_PARAMS for the controller\n", o.log.c_str());
        return 2;
    }
    std::unique_ptr<Link> link = replay_controller(o, params_text, key, session);
    auto plant_side = [](uint32_t id) {
        return id == TANDEM_PROTO_SYNC_FRAME_ID || id == TANDEM_PROTO_DRIVE1_FB_FRAME_ID ||
               id == TANDEM_PROTO_DRIVE2_FB_FRAME_ID || id == TANDEM_PROTO_SENSORS_FRAME_ID ||
               id == TANDEM_PROTO_HOST_CMD_FRAME_ID || id == TANDEM_PROTO_HOST_CMD_MAC_FRAME_ID ||
               id == TANDEM_PROTO_HB_DRIVE1_FRAME_ID ||
               id == TANDEM_PROTO_HB_DRIVE2_FRAME_ID || id == TANDEM_PROTO_HB_SENSORS_FRAME_ID;
    };
    std::vector<hal_can_frame_t> mine, theirs;
    long compared = 0, identical = 0, malformed = 0;
    std::string line;
    while (std::getline(f, line)) {
        char iface[32], body[64];
        double ts;
        if (std::sscanf(line.c_str(), "(%lf) %31s %63s", &ts, iface, body) != 3) {
            ++malformed;
            continue;
        }
        const char *hash = std::strchr(body, '#');
        if (!hash) {
            ++malformed;
            continue;
        }
        hal_can_frame_t fr{};
        fr.id = (uint32_t)std::strtoul(std::string(body, (size_t)(hash - body)).c_str(), nullptr, 16);
        const char *hex = hash + 1;
        size_t n = std::strlen(hex) / 2;
        fr.dlc = (uint8_t)std::min<size_t>(n, 8);
        for (size_t k = 0; k < fr.dlc; ++k) {
            fr.data[k] = (uint8_t)std::strtoul(std::string(hex + 2 * k, 2).c_str(), nullptr, 16);
        }
        if (plant_side(fr.id)) {
            link->send(fr);
            ControllerOutput rx;
            link->wait_command(rx, 0);
            for (auto &r : rx.frames) {
                if (r.id == TANDEM_PROTO_DRIVE_CMD_FRAME_ID) {
                    mine.push_back(r);
                }
            }
        } else if (fr.id == TANDEM_PROTO_DRIVE_CMD_FRAME_ID) {
            theirs.push_back(fr);
        }
        // a listener on a multi-CPU bus may see a command before the last input that
        // caused it: pair the two sequences in order, whenever both have one
        while (!mine.empty() && !theirs.empty()) {
            const hal_can_frame_t m = mine.front(), t = theirs.front();
            mine.erase(mine.begin());
            theirs.erase(theirs.begin());
            ++compared;
            const bool same = m.dlc == t.dlc && std::memcmp(m.data, t.data, t.dlc) == 0;
            identical += same ? 1 : 0;
        }
    }
    std::printf("replay of capture %s into the %s build: %ld command frames compared, %ld identical "
                "(%ld unreadable lines)\n", o.candump.c_str(), o.numeric.c_str(), compared, identical, malformed);
    if (!o.json.empty() && !cli::write_whole(o.json, "{\"cycles\": " + std::to_string(compared) + ", \"identical\": " +
                                                         std::to_string(identical) + "}\n")) {
        throw std::runtime_error("cannot write '" + o.json + "' (" + std::strerror(errno) + ")");
    }
    return compared > 0 && identical == compared ? 0 : 1;
}

int replay_main(const ReplayOptions &o)
{
    std::unique_ptr<LcmLogReader> log;
    try {
        log = std::make_unique<LcmLogReader>(o.log);
    } catch (const std::runtime_error &e) {
        std::fprintf(stderr, "tandem_hil replay: %s\n", e.what());
        return 2;
    }
    std::map<int64_t, ReplayCycle> cycles;  // by utime of the cycle
    std::string params_text;
    std::vector<std::pair<std::string, std::string>> params;
    double current_limit = 5.0, seed = 0;
    for (LcmEvent ev; log->next(ev);) {
        const std::string &ch = ev.channel;
        if (ch == "TANDEM_PARAMS") {
            tandem::params_t p;
            if (p.decode(ev.data, 0, (int)ev.size) > 0) {
                for (int i = 0; i < p.n; ++i) {
                    const std::string &n = p.names[i];
                    if (n.rfind("ctl.", 0) == 0 || n.rfind("model.", 0) == 0) {
                        char b[64];
                        std::snprintf(b, sizeof b, "%.17g", p.values[i]);
                        params_text += n + " " + b + "\n";
                        params.emplace_back(n, b);
                    }
                    if (n == "plant.seed") {
                        seed = p.values[i];
                    }
                    if (n == "model.current_limit") {
                        current_limit = p.values[i];
                    }
                }
            }
        } else if (ch == "TANDEM_CAN") {
            tandem::can_frame_t f;
            if (f.decode(ev.data, 0, (int)ev.size) > 0) {
                hal_can_frame_t h{};
                h.id = (uint32_t)f.id;
                h.dlc = (uint8_t)f.dlc;
                std::memcpy(h.data, f.data, 8);
                ReplayCycle &c = cycles[f.utime];
                if (f.dir == 0) {
                    c.in.push_back(h);
                } else if (h.id == TANDEM_PROTO_DRIVE_CMD_FRAME_ID) {
                    c.have_cmd = tandem_proto_drive_cmd_unpack(&c.cmd, h.data, h.dlc) == 0;
                }
            }
        }
    }
    if (!log->damage().empty()) {
        // a replay of part of a run would compare part of it and pass: refused, the damage named
        std::fprintf(stderr, "tandem_hil replay: '%s' is damaged %s; ./tandem log info names every place\n",
                     o.log.c_str(), log->damage_line().c_str());
        return 2;
    }
    BusKey key;
    try {
        key = load_bus_key(o.key_path, false);
    } catch (const std::runtime_error &e) {
        std::fprintf(stderr, "tandem_hil replay: %s (the run's key: its host commands carry its MAC)\n", e.what());
        return 2;
    }
    const uint32_t session = run_session(seed);
    if (!o.candump.empty()) {
        return replay_candump(o, params_text, key, session);
    }
    if (params_text.empty() || cycles.empty()) {
        std::fprintf(stderr, "tandem_hil replay: '%s' holds no TANDEM_PARAMS or TANDEM_CAN\n", o.log.c_str());
        return 2;
    }
    if (!o.export_stream.empty()) {
        std::vector<ReplayCycle> seq;
        for (auto &kv : cycles) {
            seq.push_back(kv.second);
        }
        return export_stream(o.export_stream, params, seq, o.export_applied, key, session);
    }
    std::unique_ptr<Link> link = replay_controller(o, params_text, key, session);

    long compared = 0, identical = 0, missing = 0;
    double worst_a = 0;
    long worst_cycle = -1;
    long n = 0;
    for (auto &kv : cycles) {
        ReplayCycle &c = kv.second;
        for (auto &f : c.in) {
            link->send(f);
        }
        ControllerOutput rx;
        bool got = link->wait_command(rx, 0);
        tandem_proto_drive_cmd_t mine{};
        for (auto &f : rx.frames) {
            if (f.id == TANDEM_PROTO_DRIVE_CMD_FRAME_ID) {
                tandem_proto_drive_cmd_unpack(&mine, f.data, f.dlc);
            } else if (getenv("TANDEM_REPLAY_DUMP") && f.id == TANDEM_PROTO_HOST_REPLY_FRAME_ID) {
                std::printf("cycle %ld reply %02x %02x %02x %02x\n", n, f.data[0], f.data[1], f.data[2], f.data[3]);
            }
        }
        if (!o.expect_identical && c.have_cmd) {
            // across builds: both integrate what was really applied, so a disturbance
            // observer cannot wander off along its (open-loop) integrator
            link->set_applied(c.cmd.enable1 ? c.cmd.current1 : 0, c.cmd.enable2 ? c.cmd.current2 : 0);
        }
        if (c.have_cmd && got) {
            ++compared;
            identical += std::memcmp(&mine, &c.cmd, sizeof mine) == 0 ? 1 : 0;
            double d = std::max(std::fabs(mine.current1 - c.cmd.current1) * TANDEM_PROTO_DRIVE_CMD_CURRENT1_SCALE,
                                std::fabs(mine.current2 - c.cmd.current2) * TANDEM_PROTO_DRIVE_CMD_CURRENT2_SCALE);
            if (getenv("TANDEM_REPLAY_DUMP") && d > 0.01) {
                std::printf("cycle %ld diff %.3f A (%d/%d vs %d/%d)\n", n, d, mine.current1, mine.current2, c.cmd.current1,
                            c.cmd.current2);
            }
            if (d > worst_a) {
                worst_a = d;
                worst_cycle = n;
            }
        } else if (c.have_cmd != got) {
            ++missing;
        }
        ++n;
    }
    const double pct = 100.0 * worst_a / current_limit;
    std::printf("replay of %s into the %s build: %ld cycles compared, %ld identical, %ld unmatched\n", o.log.c_str(),
                o.numeric.c_str(), compared, identical, missing);
    std::printf("  worst current difference %.4f A (%.3f %% of the %.1f A full scale) at cycle %ld\n", worst_a, pct,
                current_limit, worst_cycle);
    if (!o.json.empty()) {
        std::ostringstream j;
        j << "{\"cycles\": " << compared << ", \"identical\": " << identical << ", \"unmatched\": " << missing
          << ", \"max_current_diff_a\": " << worst_a << ", \"max_current_diff_pct_fs\": " << pct << "}\n";
        if (!cli::write_whole(o.json, j.str())) {
            throw std::runtime_error("cannot write '" + o.json + "' (" + std::strerror(errno) + ")");
        }
    }
    if (o.expect_identical) {
        return (identical == compared && missing == 0) ? 0 : 1;
    }
    return (missing == 0 && pct <= o.tolerance_pct) ? 0 : 1;
}

}  // namespace tandem
