#include "lcm_read.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstring>
#include <stdexcept>

namespace tandem {

namespace {
constexpr uint32_t kSync = 0xEDA1DA01u;
constexpr size_t kHeader = 28;       // sync, event number, timestamp, channel length, data length
constexpr uint32_t kMaxChannel = 256;

uint32_t be32(const uint8_t *p) { return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3]; }
}  // namespace

LcmLogReader::LcmLogReader(const std::string &path)
{
    // non-blocking: a FIFO without a writer would block the open; it is refused below as not a file
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
    struct stat st;
    if (fd < 0 || ::fstat(fd, &st) != 0) {
        if (fd >= 0) {
            ::close(fd);
        }
        throw std::runtime_error("cannot read '" + path + "'");
    }
    if (S_ISDIR(st.st_mode) || !S_ISREG(st.st_mode)) {
        ::close(fd);
        throw std::runtime_error("'" + path + "' is " + (S_ISDIR(st.st_mode) ? "a folder" : "not a file") +
                                 ", not an LCM log");
    }
    size_ = (size_t)st.st_size;
    if (size_ > 0) {
        map_ = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd, 0);
        if (map_ == MAP_FAILED) {
            map_ = nullptr;
            ::close(fd);
            throw std::runtime_error("cannot read '" + path + "'");
        }
        ::madvise(map_, size_, MADV_SEQUENTIAL);
        blob_ = (const uint8_t *)map_;
    }
    ::close(fd);
}

LcmLogReader::~LcmLogReader()
{
    if (map_) {
        ::munmap(map_, size_);
    }
}

bool LcmLogReader::next(LcmEvent &ev)
{
    while (at_ < size_) {
        const size_t left = size_ - at_;
        if (left < kHeader) {
            damage_.push_back({at_, "the file ends inside an event header (" + std::to_string(left) + " bytes left)"});
            at_ = size_;
            return false;
        }
        const uint8_t *h = blob_ + at_;
        const uint32_t clen = be32(h + 20), dlen = be32(h + 24);
        std::string problem;
        if (be32(h) != kSync) {
            problem = "no sync word where an event should start";
        } else if (clen == 0 || clen > kMaxChannel) {
            problem = "a channel name of " + std::to_string(clen) + " bytes";
        } else if (left < kHeader + clen) {
            problem = "the file ends inside an event's channel name";
        } else if ((uint64_t)dlen > (uint64_t)(left - kHeader - clen)) {
            problem = "an event of " + std::to_string(dlen) + " data bytes where " +
                      std::to_string(left - kHeader - clen) + " are left (cut short, or its length is damaged)";
        } else {
            for (uint32_t k = 0; k < clen; ++k) {
                if (h[kHeader + k] >= 0x80) {
                    problem = "a channel name that is not text";
                    break;
                }
            }
        }
        if (problem.empty()) {
            ev.timestamp = (int64_t)((uint64_t)be32(h + 12) << 32 | be32(h + 16));
            ev.channel.assign((const char *)h + kHeader, clen);
            ev.data = h + kHeader + clen;
            ev.size = dlen;
            ev.offset = at_;
            at_ += kHeader + clen + dlen;
            return true;
        }
        const uint8_t sync[4] = {0xED, 0xA1, 0xDA, 0x01};
        const uint8_t *nxt = (const uint8_t *)::memmem(blob_ + at_ + 1, size_ - at_ - 1, sync, 4);
        if (!nxt) {
            damage_.push_back({at_, problem + "; nothing readable after it"});
            at_ = size_;
            return false;
        }
        const size_t skip = (size_t)(nxt - blob_) - at_;
        damage_.push_back({at_, problem + "; " + std::to_string(skip) + " bytes skipped to the next event"});
        at_ += skip;
    }
    return false;
}

std::string LcmLogReader::damage_line() const
{
    if (damage_.empty()) {
        return "";
    }
    std::string s = "at byte " + std::to_string(damage_[0].offset) + ": " + damage_[0].what;
    if (damage_.size() > 1) {
        s += " (and " + std::to_string(damage_.size() - 1) + " more places)";
    }
    return s;
}

}  // namespace tandem
