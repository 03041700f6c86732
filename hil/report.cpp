#include "report.hpp"

#include <cstdarg>
#include <cstdio>

namespace tandem {

void Report::check(bool ok, const std::string &line)
{
    lines_.push_back((ok ? "  ok    " : "  FAIL  ") + line);
    passed_ = passed_ && ok;
}

void Report::info(const std::string &line) { lines_.push_back("  info  " + line); }

std::string strf(const char *fmt, ...)
{
    char b[512];
    va_list ap;
    va_start(ap, fmt);
    std::vsnprintf(b, sizeof b, fmt, ap);
    va_end(ap);
    return b;
}

}  // namespace tandem
