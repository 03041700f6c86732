// cli.hpp - command-line parsing for the host programs (tandem_hil,
// tandem_planar, tandem_kin): options with values, numbers read strictly
// (the whole word, finite, in range), and one error type for exit status 2.
#pragma once

#include <string>

namespace tandem::cli {

// Bad command-line input: the program prints the message and exits 2.
struct UsageError {
    std::string message;
};

// The words of a command line from argv[first] on.
class Args {
public:
    Args(int argc, char **argv, int first) : argc_(argc), argv_(argv), i_(first) {}
    bool done() const { return i_ >= argc_; }
    // The next word (an option or a positional argument).
    std::string next() { return argv_[i_++]; }
    // The value that follows option `opt`; UsageError when there is none.
    std::string value(const std::string &opt);
    // The value of `opt` as a number in [lo, hi].
    double number(const std::string &opt, double lo, double hi);
    // The value of `opt` as a whole number in [lo, hi].
    long integer(const std::string &opt, long lo, long hi);

private:
    int argc_;
    char **argv_;
    int i_;
};

// `text` as a finite number in [lo, hi]; UsageError naming `what` otherwise.
double parse_number(const std::string &text, const std::string &what, double lo, double hi);

// `text` as a whole number in [lo, hi]; UsageError naming `what` otherwise.
long parse_integer(const std::string &text, const std::string &what, long lo, long hi);

// `text` written whole into the file at `path` ("-": stdout), flushed and closed (and synced to its disk:
// a full disk may refuse bytes only then); false with errno set where any part was lost.
bool write_whole(const std::string &path, const std::string &text);

// What the program printed reached stdout whole (a redirection onto a full disk fails only at the flush);
// call last, before exiting.
bool stdout_flushed();

}  // namespace tandem::cli
