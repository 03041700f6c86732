// tandem_hil replay LOG --export STREAM: a run's controller inputs as the
// stream the node replays on any port (firmware/app/fw_replay.h), so the
// emulated board and the host builds run the same cycles.
#include "replay_export.hpp"

#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "decimal.h"
#include "fw_replay.h"
#include "tandem_proto.h"

namespace tandem {

namespace {
struct Writer {
    std::FILE *f;
    bool ok = true;
    void raw(const void *p, size_t n) { ok = ok && std::fwrite(p, 1, n, f) == n; }
    void u32(uint32_t v) { raw(&v, sizeof v); }  // little-endian hosts only (x86, ARM): checked below
    void i32(int32_t v) { raw(&v, sizeof v); }
};
}  // namespace

int export_stream(const std::string &path, const std::vector<std::pair<std::string, std::string>> &params,
                  const std::vector<ReplayCycle> &cycles, bool applied, const BusKey &key, uint32_t session)
{
    static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "the stream is little-endian");
    struct Decimal {
        int32_t m;
        int8_t e;
    };
    std::vector<Decimal> values;  // every parameter checked before the file is made
    for (auto &kv : params) {
        Decimal d;
        if (kv.first.size() >= FW_REPLAY_NAME_LEN || !decimal_parse(kv.second.c_str(), &d.m, &d.e)) {
            std::fprintf(stderr, "tandem_hil replay: parameter %s = %s cannot go into a stream\n", kv.first.c_str(),
                         kv.second.c_str());
            return 2;
        }
        values.push_back(d);
    }
    // the stream holds the bus key: as private as the key file
    const int fd = open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    std::FILE *f = fd < 0 || fchmod(fd, 0600) != 0 ? nullptr : fdopen(fd, "wb");  // (an old file's mode too)
    if (!f) {
        std::fprintf(stderr, "tandem_hil replay: cannot write '%s': %s\n", path.c_str(), std::strerror(errno));
        return 2;
    }
    Writer w{f};
    w.u32(FW_REPLAY_MAGIC);
    w.u32((uint32_t)params.size());
    w.u32((uint32_t)cycles.size());
    w.u32((applied ? (uint32_t)FW_REPLAY_APPLIED : 0u) | (uint32_t)FW_REPLAY_KEYED);
    for (size_t k = 0; k < params.size(); ++k) {
        char name[FW_REPLAY_NAME_LEN] = {};
        std::memcpy(name, params[k].first.data(), params[k].first.size());
        w.raw(name, sizeof name);
        w.i32(values[k].m);
        w.i32(values[k].e);
    }
    w.raw(key.bytes.data(), key.bytes.size());
    w.u32(session);
    const ReplayCycle *prev = nullptr;
    for (const ReplayCycle &c : cycles) {
        // what the previous cycle's command applied: the observers integrate it this cycle
        const bool has = prev && prev->have_cmd;
        w.u32((uint32_t)c.in.size());
        w.i32(has && prev->cmd.enable1 ? prev->cmd.current1 : 0);
        w.i32(has && prev->cmd.enable2 ? prev->cmd.current2 : 0);
        w.u32(has ? 1u : 0u);
        for (const hal_can_frame_t &fr : c.in) {
            uint8_t rec[16] = {};
            std::memcpy(rec, &fr.id, 4);
            rec[4] = fr.dlc;
            std::memcpy(rec + 8, fr.data, 8);
            w.raw(rec, sizeof rec);
        }
        prev = &c;
    }
    const bool closed = std::fclose(f) == 0;
    if (!w.ok || !closed) {
        std::fprintf(stderr, "tandem_hil replay: writing '%s' failed\n", path.c_str());
        std::remove(path.c_str());
        return 2;
    }
    std::printf("wrote %zu cycles and %zu parameters to %s\n", cycles.size(), params.size(), path.c_str());
    return 0;
}

}  // namespace tandem
