#include "cli.hpp"

#include <unistd.h>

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

bool write_whole(const std::string &path, const std::string &text)
{
    if (path == "-") {
        return std::fwrite(text.data(), 1, text.size(), stdout) == text.size() && std::fflush(stdout) == 0;
    }
    std::FILE *f = std::fopen(path.c_str(), "w");
    if (!f) {
        return false;
    }
    bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size() && std::fflush(f) == 0;
    ok = ok && (fsync(fileno(f)) == 0 || errno == EINVAL || errno == EROFS);  // (a pipe or a device cannot sync)
    const int saved = errno;
    ok = std::fclose(f) == 0 && ok;
    if (!ok && errno == 0) {
        errno = saved ? saved : EIO;
    }
    return ok;
}

bool stdout_flushed() { return std::fflush(stdout) == 0 && !std::ferror(stdout); }

}  // namespace tandem::cli
