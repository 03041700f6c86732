// plant_run.cpp - `tandem_hil plant`: the ODE testbed as plant nodes only (the two drives, the sensor node
// and the SYNC master at 1 kHz on the wall clock), with no host and no controller of its own: the stand-in
// for a real testbed that a controller on the bus drives and a host (./tandem rig run, ./tandem ctl) commands.
// It judges nothing: it says what its nodes saw (cycles, commands missed, overruns) and, with --log, logs
// the plant's truth and the bus as a run does.
#include <cmath>
#include <cstdio>
#include <thread>

#include "cli.hpp"
#include "runner.hpp"
#include "tandem_exit.h"
#include "timing.hpp"

extern "C" {
#include "tandem_proto.h"
}

namespace tandem {

// The support under the payload is an operator's hand, as on a bench: taken away once both drives are enabled
// and both pads have pressed the payload for kStandAfterHold with at least what friction needs to carry it
// (half its weight each over plant.mu), and put back under it, where it is, once the payload has sunk
// kCatchDrop below where it was held (the pads opening on a release: the hand catches it as it starts to
// slide), so that a released payload is set down, not dropped. A run's host takes it away after HOLD and
// never puts it back; a plant reads no heartbeat.
constexpr double kCatchDrop = 1e-4;  // m

bool Runner::plant_phase(int cycle)
{
    std::this_thread::sleep_until(wall0_ + std::chrono::microseconds(utime_));
    faults_.tick(cycle, plant_, [this](const std::string &t) { event("fault", t); });
    const Truth t = plant_.truth();
    const double need = p_.get("plant.payload_mass") * p_.get("plant.gravity") / (2 * p_.get("plant.mu"));
    if (!stand_removed_) {
        gripped_ = t.n[0] >= need && t.n[1] >= need && nodes_.enabled(0) && nodes_.enabled(1) ? gripped_ + 1 : 0;
        if (gripped_ >= cycles(kStandAfterHold)) {
            plant_.remove_stand();
            stand_removed_ = true;
            stand_off_cycle_ = cycle;
            held_z_ = t.z_m;
            event("plant", strf("stand removed: both pads press the payload with %.2f N and %.2f N (friction needs "
                                "%.2f N each)", t.n[0], t.n[1], need));
        }
    } else if (!t.dropped && t.z_m < held_z_ - kCatchDrop) {
        plant_.restore_stand();
        stand_removed_ = false;
        gripped_ = 0;
        if (pushing_) {
            plant_.set_external_force(0);
            pushing_ = false;
            event("plant", "the operator's push ends with the grip");
        }
        event("plant", strf("stand put back under the payload: the pads press it with %.2f N and %.2f N", t.n[0],
                            t.n[1]));
    }
    if (stand_removed_ && o_.push_after_s >= 0 && !pushing_ && cycle == stand_off_cycle_ + cycles(o_.push_after_s)) {
        plant_.set_external_force(o_.push_n);
        pushing_ = true;
        event("plant", strf("the operator pushes the payload with %g N along the rail (--push), until the grip opens",
                            o_.push_n));
    }
    return o_.duration_s <= 0 || cycle < cycles(o_.duration_s);
}

// the drives take this cycle's command (the link matched it to the SYNC); everything else on the bus is the
// controller's and its host's business
void Runner::plant_frames(int cycle, const ControllerOutput &out)
{
    for (const auto &f : out.frames) {
        log_.frame(utime_, f, 1);
    }
    commands_ += out.command;
    if (out.command && !out.frames.empty() && out.frames.back().id == TANDEM_PROTO_DRIVE_CMD_FRAME_ID) {
        struct tandem_proto_drive_cmd_t c;
        if (tandem_proto_drive_cmd_unpack(&c, out.frames.back().data, out.frames.back().dlc) == 0 &&
            !faults_.command_lost(cycle, [this](const std::string &t) { log_.event(utime_, "inject", t); })) {
            nodes_.command(c);
        }
    }
}

int Runner::plant_report(double wall_s)
{
    const std::string log_lost = log_.finish();
    const int n = rec_.size();
    nlohmann::json j;
    j["plant"] = true;
    j["bus"] = o_.bus;
    j["cycles"] = n;
    j["wall_s"] = wall_s;
    j["commands"] = commands_;
    j["missed_cycles"] = n - commands_;
    j["overruns"] = timing_.overruns();
    j["stale_commands"] = stale_;
    j["payload_dropped"] = rec_.drop_cycle >= 0;
    j["drive_timeout_cycle"] = timeout_cycle_;
    j["log_lost"] = log_lost;
    j["timing"] = timing_.json(o_.sched);
    if (!write_report(j, log_lost)) {
        return TANDEM_EXIT_BROKE;
    }
    std::fprintf(text_out(), "plant on %s: %d cycles in %.3f s wall, %d with a command (%d without), %d overran "
                             "their 1 ms, payload %s\n", o_.bus.c_str(), n, wall_s, commands_, n - commands_,
                 timing_.overruns(), rec_.drop_cycle >= 0 ? "DROPPED" : "not dropped");
    std::fprintf(text_out(), "%s (%s)\n", timing_.line().c_str(), o_.sched.c_str());
    return log_lost.empty() ? TANDEM_EXIT_OK : TANDEM_EXIT_BROKE;
}

}  // namespace tandem

namespace tandem {

namespace {
void plant_usage(std::FILE *o)
{
    std::fprintf(o,
                 "usage: tandem_hil plant --bus hub:HOST:PORT|socketcan:IF [options]\n"
                 "  The simulated testbed as plant nodes only: both drives, the tip/payload sensor node and the\n"
                 "  SYNC master at 1 kHz on the wall clock. No host, no controller: a controller on the bus\n"
                 "  drives it, a host commands that controller (./tandem rig run, ./tandem ctl). The stand-in\n"
                 "  for a real testbed; it judges nothing and says what its nodes saw at the end.\n"
                 "  --set KEY=VALUE        a plant.* or fault.* parameter (repeatable; firmware/params/params.csv)\n"
                 "  --seed N               sensor noise seed (plant.seed)\n"
                 "  --duration S           run for S seconds (default: until SIGINT or SIGTERM)\n"
                 "  --push F@T             an operator's push: F newtons on the payload along the rail, from T s\n"
                 "                         after the stand was taken away until the grip opens (a rig's step-force)\n"
                 "  --log FILE.lcm         the plant's truth and the bus, as a run's log\n"
                 "  --json FILE|-          the summary as JSON\n"
                 "  --quiet                no event lines\n"
                 "  Exit: 0 ended as asked, 2 bad input, 3 the bus or the log broke.\n");
}
}  // namespace

int plant_command(int argc, char **argv)
{
    RunOptions o;
    o.plant_only = o.realtime = true;
    o.controller = "external";
    Params params;
    cli::Args a(argc, argv, 2);
    while (!a.done()) {
        const std::string opt = a.next();
        if (opt == "--help" || opt == "-h") {
            plant_usage(stdout);
            return TANDEM_EXIT_OK;
        } else if (opt == "--set") {
            const std::string kv = a.value(opt);
            const auto eq = kv.find('=');
            const std::string key = kv.substr(0, eq);
            if (eq == std::string::npos || (key.rfind("plant.", 0) != 0 && key.rfind("fault.", 0) != 0)) {
                throw cli::UsageError{"plant: --set takes plant.KEY=VALUE or fault.KEY=VALUE, not '" + kv +
                                      "' (the controller's ctl.* and model.* are its own)"};
            }
            params.set(key, kv.substr(eq + 1));
        } else if (opt == "--seed") {
            params.set("plant.seed", std::to_string(a.integer(opt, 0, 2147483647)));
        } else if (opt == "--bus") {
            o.bus = a.value(opt);
        } else if (opt == "--duration") {
            o.duration_s = a.number(opt, 0.001, 1e6);
        } else if (opt == "--push") {
            const std::string v = a.value(opt);
            const auto at = v.find('@');
            if (at == std::string::npos) {
                throw cli::UsageError{"plant: --push takes F@T (newtons, seconds after the stand is taken away), not '" +
                                      v + "'"};
            }
            o.push_n = cli::parse_number(v.substr(0, at), "--push's force", -50, 50);
            o.push_after_s = cli::parse_number(v.substr(at + 1), "--push's time", 0, 1e5);
        } else if (opt == "--log") {
            o.log = a.value(opt);
        } else if (opt == "--json" || opt == "--report") {
            o.report = a.value(opt);
        } else if (opt == "--quiet") {
            o.quiet = true;
        } else {
            throw cli::UsageError{"plant: unknown option '" + opt + "' (tandem_hil plant --help)"};
        }
    }
    if (o.bus.rfind("hub:", 0) != 0 && o.bus.rfind("socketcan:", 0) != 0) {
        throw cli::UsageError{"plant: --bus hub:HOST:PORT or socketcan:IF, the bus the controller is on (got '" +
                              o.bus + "')"};
    }
    params.resolve_model(false);
    const Scenario sc{"plant", "the testbed as plant nodes", nullptr, {}};
    o.sched = realtime_priority();
    Runner r(o, params, sc);
    return r.run();
}

}  // namespace tandem
