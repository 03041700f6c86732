#include "serve.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <stdexcept>

#include <cstdio>
#include <cstring>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "link.hpp"
#include "tandem_exit.h"

namespace tandem {

namespace {

const char *const kUsage =
    "usage: tandem_hil serve\n"
    "  Runs command lines one after another in this process: each line on stdin is a JSON array of the\n"
    "  arguments after the program's name, e.g. [\"run\", \"hil/scenarios/transport.scn\", \"--bus\", \"inproc\",\n"
    "  \"--quiet\", \"--report\", \"r.json\"]; each answer is one line on stdout, {\"rc\": EXIT, \"text\": OUTPUT},\n"
    "  OUTPUT what the command printed on stdout and stderr. Takes lock-step runs, replays and sessions\n"
    "  (--realtime, plant and rig change the process for what follows: run them as tandem_hil itself).\n"
    "  Ends at the end of stdin.\n";

// stdout and stderr into a temporary file while a request runs
class Capture {
public:
    Capture() : file_(std::tmpfile())
    {
        if (!file_) {
            throw std::runtime_error(std::string("serve: no temporary file for a request's output: ") +
                                     std::strerror(errno));
        }
        std::fflush(stdout);
        std::fflush(stderr);
        // kept out of what a run starts (a firmware process must not hold the answers' pipe)
        saved_[0] = fcntl(1, F_DUPFD_CLOEXEC, 3);
        saved_[1] = fcntl(2, F_DUPFD_CLOEXEC, 3);
        if (saved_[0] < 0 || saved_[1] < 0 || dup2(fileno(file_), 1) < 0 || dup2(fileno(file_), 2) < 0) {
            const int e = errno;
            restore();
            std::fclose(file_);
            throw std::runtime_error(std::string("serve: cannot redirect a request's output: ") + std::strerror(e));
        }
    }
    ~Capture()
    {
        restore();
        std::fclose(file_);
    }
    std::string text()
    {
        restore();
        std::string s;
        std::rewind(file_);
        char buf[4096];
        size_t n;
        while ((n = std::fread(buf, 1, sizeof buf, file_)) > 0) {
            s.append(buf, n);
        }
        return s;
    }

private:
    void restore()
    {
        std::fflush(stdout);
        std::fflush(stderr);
        for (int k = 0; k < 2; ++k) {
            if (saved_[k] >= 0) {
                dup2(saved_[k], k + 1);
                close(saved_[k]);
                saved_[k] = -1;
            }
        }
    }
    FILE *file_;
    int saved_[2] = {-1, -1};
};

void answer(int rc, const std::string &text)
{
    const std::string line = nlohmann::json{{"rc", rc}, {"text", text}}.dump(-1, ' ', false,
                                                                             nlohmann::json::error_handler_t::replace);
    std::fwrite(line.data(), 1, line.size(), stdout);
    std::fputc('\n', stdout);
    std::fflush(stdout);
}

}  // namespace

int serve(int argc, char **argv, int (*dispatch)(int argc, char **argv))
{
    if (argc > 2) {
        const bool help = !std::strcmp(argv[2], "--help") || !std::strcmp(argv[2], "-h");
        std::fputs(kUsage, help ? stdout : stderr);
        return help ? TANDEM_EXIT_OK : TANDEM_EXIT_BAD_INPUT;
    }
    std::string line;
    while (std::getline(std::cin, line)) {
        std::vector<std::string> args;
        try {
            const auto j = nlohmann::json::parse(line);
            args = j.get<std::vector<std::string>>();
        } catch (const nlohmann::json::exception &e) {
            answer(TANDEM_EXIT_BAD_INPUT, std::string("serve: a request is a JSON array of strings (") + e.what() + ")\n");
            continue;
        }
        // what would change the process for the runs after it (a real-time priority, locked memory, a
        // live rig or plant on the wall clock) runs in a process of its own
        if (args.empty() || (args[0] != "run" && args[0] != "replay" && args[0] != "session") ||
            std::find(args.begin(), args.end(), "--realtime") != args.end()) {
            answer(TANDEM_EXIT_BAD_INPUT, "serve: a request is a lock-step run, a replay or a session "
                                          "(not --realtime, plant, rig or serve: run those as tandem_hil itself)\n");
            continue;
        }
        std::vector<char *> av{argv[0]};
        for (auto &a : args) {
            av.push_back(a.data());
        }
        av.push_back(nullptr);
        int rc;
        std::string text;
        try {
            Capture cap;
            rc = dispatch((int)av.size() - 1, av.data());
            text = cap.text();
        } catch (const std::runtime_error &e) {
            answer(TANDEM_EXIT_BROKE, std::string(e.what()) + "\n");
            return TANDEM_EXIT_BROKE;
        }
        answer(rc, text);
        if (g_stop_signal) {
            return 128 + g_stop_signal;
        }
    }
    // a signal while it waited for the next request (a run's handler sets the flag and ends the read)
    return g_stop_signal ? 128 + g_stop_signal : TANDEM_EXIT_OK;
}

}  // namespace tandem
