// link.hpp - how the HIL reaches the controller: a separate firmware process
// on a bus (hub or SocketCAN), or the firmware module loaded into this process
// (--bus inproc). Optionally the host build's per-cycle debug trace comes
// along (a pipe, or a callback): it is logged, and no verdict reads it.
#pragma once

#include <csignal>
#include <memory>
#include <string>
#include <vector>

#include "auth.hpp"
#include "foreign.hpp"

extern "C" {
#include "fw_host.h"
#include "fw_trace.h"
#include "hal_can.h"
#include "tandem_bus.h"
#include "tandem_hub.h"
}

namespace tandem {

// What the controller sent in one cycle.
struct ControllerOutput {
    std::vector<hal_can_frame_t> frames;
    bool command = false;     // its DRIVE_CMD for this cycle came
    int stale = 0;            // DRIVE_CMDs that answered an earlier cycle
    bool have_trace = false;  // the debug trace of the step came with it
    fw_trace_t trace{};
};

class Link {
public:
    virtual ~Link() = default;
    virtual void send(const hal_can_frame_t &f) = 0;
    // The frames of one cycle, in order.
    virtual void send_all(const std::vector<hal_can_frame_t> &frames)
    {
        for (const auto &f : frames) {
            send(f);
        }
    }
    // Collect frames from the controller until its DRIVE_CMD for this cycle
    // (its alive the low 4 bits of the cycle's SYNC counter `sync`, its crc the end-to-end
    // check over the whole counter: tandem_e2e.h; -1: any) arrives or the
    // wall-clock timeout passes; returns whether the command came.
    virtual bool wait_command(ControllerOutput &out, int timeout_ms, int sync = -1) = 0;

protected:
    // what each DRIVE_CMD is to the cycles (this cycle's, a late one, someone else's: foreign.hpp)
    CommandOrder order_;

public:
    // Wait until the controller has announced itself (boot-up heartbeat).
    virtual bool wait_boot(int timeout_ms) = 0;
    // The firmware process is known to be gone (never for inproc).
    virtual bool firmware_gone() { return false; }
    virtual void kill_firmware() {}
    // Replay: tell an in-process controller which currents were applied.
    virtual void set_applied(int32_t, int32_t) {}
    // Close the bus and reap the firmware; returns its exit status (0 for inproc and an external controller).
    virtual int finish() { return 0; }
    // One frame off the bus, waiting up to timeout_ms: 1 a frame, 0 none, -1 the bus is gone (the pre-flight
    // of an external controller talks to it before the run: external.hpp).
    virtual int recv(hal_can_frame_t &, int) { return -1; }
    // What the node measured of itself, where a link carries it (the PIL board's pil.cost: qemu_link.cpp).
    virtual std::string node_costs() const { return ""; }
    // Where the controller is, for messages (the bus, or the emulated board).
    virtual std::string where() const { return ""; }
};

struct LinkOptions {
    std::string bus;            // inproc | hub | hub:HOST:PORT | socketcan:IF
    std::string numeric;        // float | fixed
    std::string firmware_dir;   // where tandem_fw_<numeric>[.so] live
    std::string params_path;    // the firmware's parameters: a ParamsHandoff's path (no file on disk)
    bool trace = false;         // ask the host build for its debug trace
    const BusKey *key = nullptr;  // the bus key the controller is given (auth.hpp); none: it takes no command
    uint32_t session = 0;       // the controller's session (auth.hpp's run_session)
    bool external = false;      // start no controller: the one on the bus is the run's (--controller external)
    std::string qemu_image = "";  // --controller qemu: the image QEMU's mps2-an386 runs (qemu_link.cpp)
    bool qemu_lockstep = false; // ... with the bus as the cycle's deadline, under -icount
    bool lockstep = false;      // a lock-step run (not --realtime): the hub the link starts is served in its thread
};

// Open the link (start the hub and the firmware as needed); throws std::runtime_error.
std::unique_ptr<Link> open_link(const LinkOptions &o);
// The firmware in this process (link_inproc.cpp).
std::unique_ptr<Link> open_inproc_link(const LinkOptions &o);
// The processor-in-the-loop link (qemu_link.cpp).
std::unique_ptr<Link> open_qemu_link(const LinkOptions &o);

// The signal (SIGINT, SIGTERM) that asked the run to stop, or 0 (hil/runner.cpp sets it).
extern volatile sig_atomic_t g_stop_signal;

// The firmware's parameter text handed over without a file on disk: a memory file (memfd) that the
// firmware opens as /proc/self/fd/N (a child process inherits it), gone when the last holder closes it, so
// nothing is left behind, not even by a run that is killed.
class ParamsHandoff {
public:
    ParamsHandoff(const std::string &name, const std::string &text);
    ~ParamsHandoff();
    ParamsHandoff(const ParamsHandoff &) = delete;
    ParamsHandoff &operator=(const ParamsHandoff &) = delete;
    const std::string &path() const { return path_; }

private:
    int fd_ = -1;
    std::string path_;
};

}  // namespace tandem
