#include "cli.hpp"

#include <cerrno>
#include <cstdio>
#include <cmath>
#include <cstdlib>

namespace tandem::cli {

std::string Args::value(const std::string &opt)
{
    if (done()) {
        throw UsageError{opt + " needs a value"};
    }
    return next();
}

double Args::number(const std::string &opt, double lo, double hi) { return parse_number(value(opt), opt, lo, hi); }

long Args::integer(const std::string &opt, long lo, long hi) { return parse_integer(value(opt), opt, lo, hi); }

static std::string range(double lo, double hi)
{
    char b[96];
    std::snprintf(b, sizeof b, "[%g, %g]", lo, hi);
    return b;
}

double parse_number(const std::string &text, const std::string &what, double lo, double hi)
{
    char *end = nullptr;
    errno = 0;
    const double v = std::strtod(text.c_str(), &end);
    if (text.empty() || *end || errno == ERANGE || !std::isfinite(v)) {
        throw UsageError{what + " needs a number, got '" + text + "'"};
    }
    if (v < lo || v > hi) {
        throw UsageError{what + " = " + text + " is out of range " + range(lo, hi)};
    }
    return v;
}

long parse_integer(const std::string &text, const std::string &what, long lo, long hi)
{
    char *end = nullptr;
    errno = 0;
    const long v = std::strtol(text.c_str(), &end, 10);
    if (text.empty() || *end || errno == ERANGE) {
        throw UsageError{what + " needs a whole number, got '" + text + "'"};
    }
    if (v < lo || v > hi) {
        throw UsageError{what + " = " + text + " is out of range " + range((double)lo, (double)hi)};
    }
    return v;
}

}  // namespace tandem::cli
