// lcm_log.hpp - the run's LCM log, written with liblcm's event log API with
// simulated time as every event's timestamp, so lock-step runs repeat byte for
// byte; and, given an LCM URL, the same messages published live on it.
#pragma once

#include <lcm/eventlog.h>
#include <lcm/lcm.h>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace tandem {

class LcmLog {
public:
    explicit LcmLog(const std::string &path, const std::string &live_url = "")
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
        lcm_eventlog_write_event(log_, &ev);
    }

private:
    lcm_eventlog_t *log_ = nullptr;
    lcm_t *live_ = nullptr;
    std::vector<uint8_t> buf_;
    int64_t num_ = 0;
};

}  // namespace tandem
