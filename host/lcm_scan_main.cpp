// tandem_lcm_scan - what an LCM log holds, per channel, in one pass over its
// event headers (no message is decoded): the counts, sizes, first and last
// times, the fingerprint that tells the type, the gaps, and where the log is
// damaged. `./tandem log info` is built on it (tandem_tools.commands.log decodes the
// few messages it summarises: the run's parameters and events, asked for with
// --keep). JSON on stdout. Exit: 0 read (damaged or not: the damage is in the
// report); 2 the file cannot be read, or bad usage.
#include <algorithm>
#include <cinttypes>
#include <cstdio>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "lcm_read.hpp"

namespace {

struct Channel {
    long count = 0;
    uint64_t bytes = 0;
    int64_t first = 0, last = 0;
    uint64_t fingerprint = 0;
    long other_types = 0;  // events whose fingerprint is not the first one's
    std::vector<uint32_t> gaps;  // us between events, clamped (a gap beyond 71 min is "very long")
    std::vector<std::pair<size_t, uint32_t>> kept;  // (data's byte offset, size) of a --keep channel
};

uint64_t fingerprint_of(const tandem::LcmEvent &e)
{
    uint64_t f = 0;
    for (uint32_t k = 0; k < 8 && k < e.size; ++k) {
        f = f << 8 | e.data[k];
    }
    return e.size >= 8 ? f : 0;
}

int usage(const char *why)
{
    std::fprintf(stderr, "tandem_lcm_scan: %s\nusage: tandem_lcm_scan LOG [--keep CHANNEL]... [--keep-max N]\n", why);
    return 2;
}

}  // namespace

int main(int argc, char **argv)
{
    std::string path;
    std::set<std::string> keep;
    long keep_max = 0;  // 0: every one
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--keep" && i + 1 < argc) {
            keep.insert(argv[++i]);
        } else if (a == "--keep-max" && i + 1 < argc) {
            char *end = nullptr;
            keep_max = std::strtol(argv[++i], &end, 10);
            if (!end || *end || keep_max < 0) {
                return usage("--keep-max takes a count");
            }
        } else if (a == "-h" || a == "--help") {
            std::printf("tandem_lcm_scan LOG [--keep CHANNEL]... [--keep-max N]: per channel of an LCM log its count,\n"
                        "bytes, first and last time [us], type fingerprint, gaps; where the log is damaged; the byte\n"
                        "offsets of the first N (0: all, the default) messages of each --keep channel. JSON on stdout.\n");
            return 0;
        } else if (a.size() > 1 && a[0] == '-') {
            return usage(("unknown option " + a).c_str());
        } else if (path.empty()) {
            path = a;
        } else {
            return usage("one LOG only");
        }
    }
    if (path.empty()) {
        return usage("no LOG given");
    }
    try {
        tandem::LcmLogReader log(path);
        std::map<std::string, Channel> chans;
        long events = 0;
        Channel *c = nullptr;
        std::string last_name;
        for (tandem::LcmEvent e; log.next(e);) {
            ++events;
            if (!c || e.channel != last_name) {  // logs interleave few channels: look up only on a change
                c = &chans[e.channel];
                last_name = e.channel;
            }
            const uint64_t fp = fingerprint_of(e);
            if (c->count == 0) {
                c->first = e.timestamp;
                c->fingerprint = fp;
            } else {
                // the gaps between distinct times: a channel that carries bursts (TANDEM_CAN: several frames
                // a cycle, one time) has its period between bursts, not the zeros within them
                const int64_t g = e.timestamp - c->last;
                if (g > 0) {
                    c->gaps.push_back(g > (int64_t)UINT32_MAX ? UINT32_MAX : (uint32_t)g);
                }
                c->other_types += fp != c->fingerprint;
            }
            c->last = e.timestamp;
            ++c->count;
            c->bytes += e.size;
            if (keep.count(e.channel) && (keep_max == 0 || (long)c->kept.size() < keep_max)) {
                c->kept.emplace_back(e.offset + 28 + e.channel.size(), e.size);  // past the header and the name
            }
        }
        nlohmann::json j;
        j["log"] = path;
        j["bytes"] = log.size();
        j["events"] = events;
        j["damage"] = nlohmann::json::array();
        for (const auto &d : log.damage()) {
            j["damage"].push_back({{"offset", d.offset}, {"what", d.what}});
        }
        j["channels"] = nlohmann::json::object();
        for (auto &kv : chans) {
            Channel &ch = kv.second;
            char fp[17];
            std::snprintf(fp, sizeof fp, "%016" PRIx64, ch.fingerprint);
            double med = 0;
            uint32_t largest = 0;
            long gaps = 0;
            if (!ch.gaps.empty()) {
                largest = *std::max_element(ch.gaps.begin(), ch.gaps.end());
                std::vector<uint32_t> g = ch.gaps;
                std::nth_element(g.begin(), g.begin() + (long)g.size() / 2, g.end());
                med = g[g.size() / 2];
                if (g.size() % 2 == 0) {  // the median of an even count: the mean of the middle two
                    const uint32_t lo = *std::max_element(g.begin(), g.begin() + (long)g.size() / 2);
                    med = 0.5 * ((double)lo + med);
                }
                for (uint32_t x : ch.gaps) {
                    gaps += med > 0 && x > 3 * med;  // longer than three usual periods
                }
            }
            auto &o = j["channels"][kv.first];
            o = {{"count", ch.count}, {"bytes", ch.bytes}, {"first_us", ch.first}, {"last_us", ch.last},
                 {"fingerprint", fp}, {"other_types", ch.other_types}, {"median_gap_us", med},
                 {"largest_gap_us", largest}, {"gaps", gaps}};
            if (keep.count(kv.first)) {
                o["kept"] = ch.kept;
            }
        }
        // a name that is not UTF-8 (the log's path) is shown with replacement characters, not refused
        std::printf("%s\n", j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace).c_str());
        return 0;
    } catch (const std::exception &e) {
        std::fprintf(stderr, "tandem_lcm_scan: %s\n", e.what());
        return 2;
    }
}
