// lcm_log.hpp - the run's LCM log, written with liblcm's event log API with
// simulated time as every event's timestamp, so lock-step runs repeat byte for
// byte; and, given an LCM URL, the same messages published live on it.
#pragma once

#include <lcm/eventlog.h>
#include <lcm/lcm.h>

#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

namespace tandem {

class LcmLog {
public:
    explicit LcmLog(const std::string &path, const std::string &live_url = "") : path_(path)
    {
        if (!path.empty()) {
            log_ = lcm_eventlog_create(path.c_str(), "w");
            if (!log_) {
                throw std::runtime_error("cannot write the log '" + path + "'");
            }
        }
        if (!live_url.empty()) {
            live_ = lcm_create(live_url.c_str());
            if (!live_) {
                throw std::runtime_error("cannot publish on LCM at '" + live_url + "' (a udpm:// URL needs a multicast route)");
            }
        }
    }
    ~LcmLog()
    {
        finish();
        if (log_) {
            lcm_eventlog_destroy(log_);
        }
        if (live_) {
            lcm_destroy(live_);
        }
    }
    LcmLog(const LcmLog &) = delete;
    LcmLog &operator=(const LcmLog &) = delete;
    bool active() const { return log_ != nullptr || live_ != nullptr; }
    template <class T>
    void write(const char *channel, int64_t utime, const T &msg)
    {
        if (!active()) {
            return;
        }
        int n = msg.getEncodedSize();
        buf_.resize(n);
        msg.encode(buf_.data(), 0, n);
        if (live_) {
            lcm_publish(live_, channel, buf_.data(), (unsigned)n);
        }
        if (!log_) {
            return;
        }
        lcm_eventlog_event_t ev{};
        ev.eventnum = num_++;
        ev.timestamp = utime;
        ev.channellen = (int32_t)std::char_traits<char>::length(channel);
        ev.datalen = n;
        ev.channel = const_cast<char *>(channel);
        ev.data = buf_.data();
        if (lcm_eventlog_write_event(log_, &ev) != 0 && error_.empty()) {
            failed(num_ - 1);
        }
    }
    // The log written whole: flushed and synced to its disk. Empty when it is, else what was lost: the path,
    // the reason, and the event it ends before (a full disk, a file that takes no more). Idempotent.
    const std::string &finish()
    {
        if (log_ && !finished_) {
            finished_ = true;
            if (error_.empty() && (std::fflush(log_->f) != 0 || std::ferror(log_->f) ||
                                   (fsync(fileno(log_->f)) != 0 && errno != EINVAL && errno != EROFS))) {
                failed(num_);
            }
        }
        return error_;
    }

private:
    void failed(int64_t event)
    {
        error_ = "the log '" + path_ + "' is cut short: " + std::strerror(errno ? errno : EIO) + "; it holds " +
                 std::to_string(event) + " of the run's events at most";
    }
    std::string path_, error_;
    bool finished_ = false;
    lcm_eventlog_t *log_ = nullptr;
    lcm_t *live_ = nullptr;
    std::vector<uint8_t> buf_;
    int64_t num_ = 0;
};

}  // namespace tandem
