#include "serve.hpp"

#include <unistd.h>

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
    "  OUTPUT what the command printed on stdout and stderr. Ends at the end of stdin.\n";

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
        saved_[0] = dup(1);
        saved_[1] = dup(2);
        dup2(fileno(file_), 1);
        dup2(fileno(file_), 2);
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
        if (saved_[0] >= 0) {
            std::fflush(stdout);
            std::fflush(stderr);
            dup2(saved_[0], 1);
            dup2(saved_[1], 2);
            close(saved_[0]);
            close(saved_[1]);
            saved_[0] = saved_[1] = -1;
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
        if (args.empty() || args[0] == "serve") {
            answer(TANDEM_EXIT_BAD_INPUT, "serve: a request names a command (run, replay, ...), not serve\n");
            continue;
        }
        std::vector<char *> av{argv[0]};
        for (auto &a : args) {
            av.push_back(a.data());
        }
        av.push_back(nullptr);
        int rc;
        std::string text;
        {
            Capture cap;
            rc = dispatch((int)av.size() - 1, av.data());
            text = cap.text();
        }
        answer(rc, text);
        if (g_stop_signal) {
            return 128 + g_stop_signal;
        }
    }
    return TANDEM_EXIT_OK;
}

}  // namespace tandem
