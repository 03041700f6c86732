// report.hpp - a run's verdict: figures (JSON), the check lines a person
// reads, pass or fail.
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "tandem_figures_gen.h"

namespace tandem {

class Report {
public:
    // A judged figure: ok or not, with the line that says so.
    void check(bool ok, const std::string &line);
    // A line reported and not judged.
    void info(const std::string &line);
    // A figure, by its name in the schema (fig::NAME, firmware/params/figures.csv).
    void figure(const char *name, nlohmann::json value) { figures_[name] = std::move(value); }
    const nlohmann::json &figures() const { return figures_; }
    bool passed() const { return passed_; }
    const std::vector<std::string> &lines() const { return lines_; }

private:
    nlohmann::json figures_ = nlohmann::json::object();
    std::vector<std::string> lines_;
    bool passed_ = true;
};

// printf into a std::string
std::string strf(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

// a number as the shortest text that reads back the same to 9 digits
inline std::string dec(double v) { return strf("%.9g", v); }

// a generated name, or `fallback` where there is none
inline const char *name_or(const char *n, const char *fallback) { return n ? n : fallback; }

}  // namespace tandem
