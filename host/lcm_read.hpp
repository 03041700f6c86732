// lcm_read.hpp - an LCM event log read without trusting it (liblcm's reader
// trusts each event's lengths: a damaged one makes it allocate gigabytes or
// crash). Every header is checked against what is left of the file; damage
// is recorded with its byte offset and reading resumes at the next sync
// word. The same rules as tools/tandem_tools/lcmfile.py.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace tandem {

struct LcmEvent {
    int64_t timestamp = 0;  // us
    std::string channel;
    const uint8_t *data = nullptr;  // into the reader's copy of the file
    uint32_t size = 0;
    size_t offset = 0;
};

struct LcmDamage {
    size_t offset;
    std::string what;
};

class LcmLogReader {
public:
    // the whole file (mapped, not copied); std::runtime_error when it cannot be read
    explicit LcmLogReader(const std::string &path);
    // a log in memory, read where it lies (the caller keeps it alive)
    LcmLogReader(const uint8_t *data, size_t size) : blob_(data), size_(size) {}
    ~LcmLogReader();
    LcmLogReader(const LcmLogReader &) = delete;
    LcmLogReader &operator=(const LcmLogReader &) = delete;
    size_t size() const { return size_; }
    // the next readable event; false at the end
    bool next(LcmEvent &ev);
    const std::vector<LcmDamage> &damage() const { return damage_; }
    // "" or the first damage as one line ("at byte N: ...")
    std::string damage_line() const;

private:
    const uint8_t *blob_ = nullptr;
    size_t size_ = 0;
    void *map_ = nullptr;  // the mapping, or null for an empty file
    size_t at_ = 0;
    std::vector<LcmDamage> damage_;
};

}  // namespace tandem
