#include "link.hpp"
#include "child.hpp"
#include "foreign.hpp"

#include <sys/mman.h>

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <stdexcept>

#include "tandem_proto.h"

extern char **environ;

namespace tandem {

namespace {

// how long a wait for the controller polls the hub before it sleeps (us)
constexpr long kSpinUs = 150;

// The firmware as its own process on a real transport.
class ProcessLink : public Link {
public:
    explicit ProcessLink(const LinkOptions &o) : keyed_(o.key != nullptr), external_(o.external), lockstep_(o.lockstep)
    {
        std::string url = o.bus;
        if (url == "hub") {
            char err[256];
            hub_ = tandem_hub_start("127.0.0.1", 0, err, sizeof err);
            if (!hub_) {
                throw std::runtime_error(err);
            }
            url = "hub:127.0.0.1:" + std::to_string(tandem_hub_port(hub_));
        }
        char err[512];
        bus_ = tandem_bus_open(url.c_str(), err, sizeof err);
        if (!bus_) {
            stop_hub();
            throw std::runtime_error(err);
        }
        if (external_) {
            return;  // the controller is whatever node answers on this bus
        }
        std::string exe = o.firmware_dir + "/tandem_fw_" + o.numeric;
        // --parent: the firmware ends with this process, however it ends (a SIGKILL too)
        std::vector<std::string> args = {exe, "--bus", url, "--params", o.params_path, "--parent",
                                         std::to_string(getpid()), "--session", std::to_string(o.session)};
        if (o.key) {
            args.push_back("--key");
            args.push_back(o.key->path);
        } else {
            args.push_back("--no-key");
        }
        int fds[2] = {-1, -1};
        if (o.trace) {
            if (pipe(fds) != 0) {
                throw std::runtime_error("pipe failed");
            }
            trace_fd_ = fds[0];
            args.push_back("--trace-fd");
            args.push_back(std::to_string(fds[1]));
        }
        std::vector<char *> argv;
        for (auto &a : args) {
            argv.push_back(a.data());
        }
        argv.push_back(nullptr);
        posix_spawn_file_actions_t fa;
        posix_spawn_file_actions_init(&fa);
        if (fds[0] >= 0) {
            posix_spawn_file_actions_addclose(&fa, fds[0]);
        }
        // a process group of its own: a terminal's Ctrl-C reaches the HIL alone, which stops the run and then
        // the firmware (which ends with the HIL in any case: --parent)
        posix_spawnattr_t attr;
        posix_spawnattr_init(&attr);
        posix_spawnattr_setpgroup(&attr, 0);
        posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP);
        const int rc = posix_spawn(&child_.pid, exe.c_str(), &fa, &attr, argv.data(), environ);
        posix_spawnattr_destroy(&attr);
        posix_spawn_file_actions_destroy(&fa);
        if (fds[1] >= 0) {
            close(fds[1]);
        }
        if (rc != 0) {
            throw std::runtime_error("cannot start " + exe);
        }
    }
    ~ProcessLink() override { finish(); }

    void send(const hal_can_frame_t &f) override
    {
        if (bus_) {
            tandem_bus_send(bus_, &f);
            pump(0);
        }
    }
    void send_all(const std::vector<hal_can_frame_t> &frames) override
    {
        if (bus_ && !frames.empty()) {
            tandem_bus_send_many(bus_, frames.data(), (int)frames.size());
            pump(0);
        }
    }

    int recv(hal_can_frame_t &f, int timeout_ms) override
    {
        return bus_ ? recv_us(f, timeout_ms < 0 ? -1L : 1000L * timeout_ms) : -1;
    }

    bool firmware_gone() override
    {
        if (external_) {
            return false;  // not ours to know: a controller that stops answering misses its deadlines
        }
        return child_.gone();
    }

    void kill_firmware() override { child_.kill_now(); }

    bool wait_boot(int timeout_ms) override
    {
        for (int waited = 0; waited < timeout_ms; waited += 20) {
            hal_can_frame_t f;
            int r = tandem_bus_recv(bus_, &f, 20);
            if (r < 0) {
                return false;
            }
            // the boot-up heartbeat, whole: with its MAC frame where the controller has a key
            if (r == 1 && f.id == (keyed_ ? TANDEM_PROTO_HB_CTRL_MAC_FRAME_ID : TANDEM_PROTO_HB_CTRL_FRAME_ID)) {
                if (hub_ && lockstep_) {
                    // both ends are on the hub: in lock-step this thread serves it from now on, while it
                    // waits for the controller (two wake-ups of a cycle's four saved)
                    tandem_hub_take(hub_);
                    pumped_ = true;
                }
                return true;
            }
            if (r == 0 && firmware_gone()) {
                return false;
            }
        }
        return false;
    }

    bool wait_command(ControllerOutput &out, int timeout_ms, int sync) override
    {
        using clk = std::chrono::steady_clock;
        auto deadline = clk::now() + std::chrono::milliseconds(timeout_ms);
        order_.cycle_starts(sync);
        for (;;) {
            // to the microsecond: counted in milliseconds, the last part of one would be waited with 0, a spin
            // that at a real-time priority starves the hub and the controller it waits for
            const long left_us = (long)std::chrono::duration_cast<std::chrono::microseconds>(deadline - clk::now()).count();
            if (left_us <= 0) {
                return false;
            }
            const int left = (int)(left_us / 1000);
            hal_can_frame_t f;
            int r = recv_us(f, std::min(left_us, 20000L));
            if (r < 0) {
                return false;
            }
            if (r == 0) {
                if (firmware_gone() || g_stop_signal) {
                    return false;  // (a SIGINT or SIGTERM: the run stops at this cycle)
                }
                continue;
            }
            out.frames.push_back(f);
            const CommandOrder::Is is =
                f.id == TANDEM_PROTO_DRIVE_CMD_FRAME_ID ? order_.see(f, sync) : CommandOrder::Is::kThis;
            if (is == CommandOrder::Is::kSecond || is == CommandOrder::Is::kFailing) {
                continue;  // someone else's (the runner reports it): still waiting for the controller's
            }
            if (f.id == TANDEM_PROTO_DRIVE_CMD_FRAME_ID && is == CommandOrder::Is::kLate) {
                ++out.stale;  // a late step's command: its trace record goes too
                fw_trace_t discard;
                if (trace_fd_ >= 0) {
                    read_trace(discard, std::max(left, 200));
                }
            } else if (f.id == TANDEM_PROTO_DRIVE_CMD_FRAME_ID) {
                out.command = true;
                // the trace of this step was written before the command was sent
                out.have_trace = trace_fd_ >= 0 && read_trace(out.trace, std::max(left, 200));
                return true;
            }
        }
    }

    int finish() override
    {
        if (bus_) {
            tandem_bus_close(bus_);
            bus_ = nullptr;
        }
        const int status = child_.stop();  // the run is over: the firmware is asked to stop, then insisted
        if (trace_fd_ >= 0) {
            close(trace_fd_);
            trace_fd_ = -1;
        }
        stop_hub();
        return status;
    }

private:
    bool read_trace(fw_trace_t &t, int timeout_ms)
    {
        char *p = reinterpret_cast<char *>(&t);
        size_t n = sizeof t;
        while (n) {
            struct pollfd pf = {trace_fd_, POLLIN, 0};
            if (poll(&pf, 1, timeout_ms) <= 0) {
                return false;
            }
            ssize_t r = read(trace_fd_, p, n);
            if (r <= 0) {
                return false;
            }
            p += r;
            n -= (size_t)r;
        }
        return true;
    }
    void stop_hub()
    {
        if (hub_) {
            tandem_hub_stop(hub_);
            hub_ = nullptr;
        }
    }
    // one frame within timeout_us (< 0: however long it takes): where this thread serves the hub, its
    // turns until one came
    int recv_us(hal_can_frame_t &f, long timeout_us)
    {
        if (!pumped_) {
            return tandem_bus_recv_us(bus_, &f, timeout_us);
        }
        using clk = std::chrono::steady_clock;
        const auto start = clk::now();
        const auto deadline = timeout_us < 0 ? clk::time_point::max() : start + std::chrono::microseconds(timeout_us);
        for (;;) {
            const int r = tandem_bus_recv_us(bus_, &f, 0);
            if (r != 0) {
                last_wait_ = clk::now() - start;
                return r;
            }
            const auto now = clk::now();
            const long left = timeout_us < 0 ? 20000L
                                             : (long)std::chrono::duration_cast<std::chrono::microseconds>(deadline - now).count();
            if (left <= 0) {
                return 0;
            }
            // the controller's answer takes tens of microseconds: looked for without sleeping that long
            // first, so that this thread is not woken after it (a wake-up costs about as much again); only
            // while answers come that soon (on a busy machine they do not, and the turn sleeps at once)
            const auto spin_for = std::chrono::microseconds(kSpinUs);
            const bool spin = last_wait_ < spin_for && now - start < spin_for;
            pump(spin ? 0 : (int)std::max(1L, left / 1000));  // a turn returns as soon as a client sends
        }
    }
    void pump(int max_ms)
    {
        if (pumped_) {
            tandem_hub_pump(hub_, max_ms);
        }
    }
    tandem_hub_t *hub_ = nullptr;
    bool pumped_ = false;
    std::chrono::steady_clock::duration last_wait_{};  // how long the last frame waited for took
    tandem_bus_t *bus_ = nullptr;
    bool keyed_;  // the controller has a key: its heartbeats come with their MAC frame
    bool external_;  // no firmware process of ours
    bool lockstep_;  // a lock-step run: once all are on its own hub, this thread serves it
    Child child_;
    int trace_fd_ = -1;
};

}  // namespace

ParamsHandoff::ParamsHandoff(const std::string &name, const std::string &text)
{
    fd_ = memfd_create(name.c_str(), 0);  // no close-on-exec: the firmware process inherits it
    if (fd_ < 0 || write(fd_, text.data(), text.size()) != (ssize_t)text.size()) {
        if (fd_ >= 0) {
            close(fd_);
        }
        throw std::runtime_error("cannot hand the firmware its parameters (memfd_create: " +
                                 std::string(std::strerror(errno)) + ")");
    }
    path_ = "/proc/self/fd/" + std::to_string(fd_);  // (no /dev/fd in a bare devtmpfs, as in the VM)
}

ParamsHandoff::~ParamsHandoff()
{
    if (fd_ >= 0) {
        close(fd_);
    }
}

std::unique_ptr<Link> open_link(const LinkOptions &o)
{
    if (!o.qemu_image.empty()) {
        return open_qemu_link(o);
    }
    if (o.bus == "inproc" && !o.external) {
        return open_inproc_link(o);
    }
    if (o.bus == "hub" || o.bus.rfind("hub:", 0) == 0 || o.bus.rfind("socketcan:", 0) == 0) {
        return std::make_unique<ProcessLink>(o);
    }
    throw std::runtime_error("unknown --bus '" + o.bus + "' (want inproc, hub, hub:HOST:PORT or socketcan:IF)");
}

}  // namespace tandem
