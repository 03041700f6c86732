// external.hpp - a controller the HIL did not start (--controller external: a flashed board, a process
// started by hand). Before the first SYNC the HIL finds it on the bus by its heartbeat, reads its identity
// over UDS (22 F181: application and numeric build; 22 F1A1: the hash of the parameter schema it was built
// with), learns its session and the freshness it expects, checks that it is IDLE, then writes the run's
// ctl.* and model.* values over the bus and reads each back (docs/hil.md "A board in the loop").
#pragma once

#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>

#include "auth.hpp"
#include "link.hpp"
#include "params.hpp"

namespace tandem {

struct ExternalController {
    std::string build;         // what 22 F181 answered ("CTL" and the numeric build's letter)
    std::string numeric;       // float | fixed
    uint32_t schema_hash = 0;  // 22 F1A1
    uint32_t session = 0;      // the controller's session (its NOT_AUTHENTICATED replies say it)
    uint32_t fresh = 0;        // the last host freshness used: the run's commands go on above it
    uint32_t hb_fresh = 0;     // the last heartbeat counter taken
    int mode = -1, fault = 0;  // as its authenticated heartbeat says
    int written = 0, unchanged = 0;  // values written and read back equal; values that already were
    int adopted = 0;                 // values taken from the controller (a rig's run)
};

// The controller cannot take this run (exit 4): the reason, and nothing written on it (or what was written
// is restored).
struct ExternalRefused {
    std::string reason;
};

// The pre-flight over `link` (opened with LinkOptions::external). `start` sets where its sequence numbers
// and freshness begin: random for a controller on a bus, so that no recording of an earlier pre-flight
// answers this one (docs/protocol.md); the run's seed's for the emulated board, whose session is the same at
// every start, so that a lock-step run's log is too. `say` gets one line per step done.
// With `adopted` (a rig's run: tandem_hil rig), every ctl.* and model.* value the run did not set (p.was_set)
// is first taken into p from the controller, then `adopted` is called (the scenario's derivation runs on the
// controller's model), then what differs is written as for any run.
// Throws ExternalRefused, or std::runtime_error where the bus broke or the controller stopped answering.
ExternalController preflight_external(Link &link, const std::string &bus, const BusKey &key, Params &p,
                                      uint32_t start, const std::function<void(const std::string &)> &say,
                                      const std::function<void()> &adopted = nullptr);

}  // namespace tandem
