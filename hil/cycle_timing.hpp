// cycle_timing.hpp - how a run's cycles kept time on the wall clock (the report's "timing"): the SYNC's period
// (its jitter: how far each period is from the DBC's 1 ms) and how late each SYNC went out against its
// schedule, the plant step's time, the controller's command latency (the SYNC out to its DRIVE_CMD in: the
// bus both ways and the controller's step), and the cycles whose work ran past the end of their period.
// Each as p50 / p99 / max in microseconds. Measured in every run; it matters with --realtime, where the HIL
// is the bus's SYNC master on the wall clock (in lock-step the cycles wait for each other by design).
#pragma once

#include <chrono>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "stats.hpp"
#include "timing.hpp"

namespace tandem {

class CycleTiming {
public:
    using clk = std::chrono::steady_clock;
    void sync_sent(clk::time_point t, clk::time_point due)
    {
        if (have_sync_) {
            jitter_.push_back(std::fabs(us(t - last_sync_) - (double)kPeriodUs));
        }
        late_.push_back(us(t - due));
        last_sync_ = t;
        have_sync_ = true;
    }
    void command_in(clk::time_point t) { latency_.push_back(us(t - last_sync_)); }
    void physics(clk::duration d) { step_.push_back(us(d)); }
    void cycle_done(clk::time_point t, clk::time_point period_end)
    {
        ++cycles_;
        overruns_ += t > period_end;
    }
    int overruns() const { return overruns_; }
    nlohmann::json json(const std::string &sched) const
    {
        return {{"sync_jitter_us", three(jitter_)}, {"sync_late_us", three(late_)}, {"step_us", three(step_)},
                {"command_latency_us", three(latency_)}, {"overruns", overruns_}, {"cycles", cycles_},
                {"scheduling", sched}};
    }
    // one line for the terminal
    std::string line() const
    {
        auto f = [](const char *what, const std::vector<double> &v) {
            char b[160];
            std::snprintf(b, sizeof b, "%s %.0f/%.0f/%.0f", what, percentile(v, 50), percentile(v, 99),
                          v.empty() ? 0.0 : *std::max_element(v.begin(), v.end()));
            return std::string(b);
        };
        char tail[96];
        std::snprintf(tail, sizeof tail, " us (p50/p99/max); %d of %d cycles overran their 1 ms", overruns_, cycles_);
        return "  timing  " + f("SYNC jitter", jitter_) + ", " + f("command latency", latency_) + ", " +
               f("plant step", step_) + tail;
    }

private:
    static double us(clk::duration d) { return std::chrono::duration<double, std::micro>(d).count(); }
    static nlohmann::json three(const std::vector<double> &v)
    {
        return {{"p50", percentile(v, 50)}, {"p99", percentile(v, 99)},
                {"max", v.empty() ? 0.0 : *std::max_element(v.begin(), v.end())}, {"n", v.size()}};
    }
    std::vector<double> jitter_, late_, step_, latency_;
    clk::time_point last_sync_;
    bool have_sync_ = false;
    int overruns_ = 0, cycles_ = 0;
};

}  // namespace tandem
