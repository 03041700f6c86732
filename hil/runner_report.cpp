// runner_report.cpp - the end of a run: the kind's verdict on the record,
// the refusals and faults, the summary on the terminal and the JSON report.
#include <algorithm>
#include <cerrno>
#include <cstring>
#include <csignal>
#include <cstdio>
#include <fstream>

#include "cli.hpp"
#include "runner.hpp"
#include "tandem_exit.h"
#include "timing.hpp"

extern "C" {
#include "tandem_proto_meta.h"
}

namespace tandem {

bool Runner::write_report(const nlohmann::json &j, const std::string &log_lost) const
{
    if (o_.report == "-") {
        std::printf("%s\n", j.dump(1).c_str());  // on stdout, the text on stderr (--json -)
    } else if (!o_.report.empty() && !cli::write_whole(o_.report, j.dump(1) + "\n")) {
        std::fprintf(stderr, "tandem_hil: cannot write the report '%s' (%s)%s\n", o_.report.c_str(), std::strerror(errno),
                     log_lost.empty() ? "" : ("; " + log_lost).c_str());
        return false;
    }
    return true;
}

void Runner::bus_checks(Report &rep) const
{
    for (const auto &r : rec_.refusals) {
        rep.check(false, r);
    }
    if (interrupted_) {
        rep.check(false, std::string("interrupted by ") + (interrupted_ == SIGINT ? "SIGINT" : "SIGTERM") +
                             " after " + std::to_string(rec_.size()) + " cycles: not a whole run");
    }
    for (const auto &e : command_errors_) {
        rep.check(false, e);
    }
    const auto second = foreign_.counts().find(ForeignFrames::kSecondCommand);
    if (second != foreign_.counts().end()) {
        // two nodes answered SYNCs: the drives took the first to come, whoever sent it
        rep.check(false, strf("%ld SYNC(s) were answered by two DRIVE_CMDs: another node on the bus sends drive "
                              "commands, and the drives may have obeyed it (their end-to-end check guards against "
                              "mistakes, not against a node that reads the SYNC: docs/protocol.md)", second->second));
    }
    if (!obeyed_.empty()) {
        // someone else commanded the controller as its host node: what the run shows is not the scenario's
        rep.check(false, strf("the controller obeyed %zu command(s) the HIL did not send, the first %s: another "
                              "client on the bus sent them as the host node (the host byte is a label, not an "
                              "authentication: docs/protocol.md)", obeyed_.size(), obeyed_.front().c_str()));
    }
}

int Runner::report(double wall_s, int fw_status)
{
    Report rep;
    const bool refused = refused_cycle_ >= 0;
    if (!gave_up_ && rec_.action_cycle >= 0 && !refused) {
        sc_.kind->judge(rec_, Checks(sc_.checks), rep);
    }
    bus_checks(rep);
    // a log lost in part (a full disk): the run's record is not whole, and says so
    const std::string log_lost = log_.finish();
    if (!log_lost.empty()) {
        rep.check(false, log_lost);
    }
    if (missed_ > 0) {
        // the defined outcome of a missed deadline: the run fails (3), saying what happened after it
        const std::string deadline = o_.realtime ? "the end of its 1 ms period (--realtime)"
                                                 : "--cycle-timeout-ms " + std::to_string(o_.cycle_timeout_ms);
        std::string after = in_step_from_ >= 0
                                ? "; in step again from cycle " + std::to_string(in_step_from_) +
                                      (stale_after_ ? ", yet " + std::to_string(stale_after_) + " late commands after it"
                                                    : ", every command after it answering its own SYNC")
                                : "; never in step again";
        // under --realtime a late command is what the drives' timeout is for: it fails the run only if they
        // timed out; in lock-step any missed deadline does
        const std::string line = std::string(o_.realtime ? "real time" : "lock-step") +
                                 ": the controller missed its deadline (" + deadline + ") in " +
                             std::to_string(missed_) + " cycles, " + std::to_string(first_missed_) + " to " +
                             std::to_string(last_missed_) + "; " + std::to_string(stale_) +
                             " late commands discarded" + after +
                             (timeout_cycle_ >= 0 ? "; the drives timed out at cycle " + std::to_string(timeout_cycle_) +
                                                        " (" + dec(p_.get("plant.cmd_timeout")) + "-cycle timeout)"
                                                  : "");
        if (o_.controller != "spawn" && missed_in_row_ >= kSilentCycles) {
            rep.check(false, strf("the controller stopped answering: no command from cycle %d (t = %.3f s) on",
                                  silent_from_, silent_from_ * kPeriod));
        }
        if (missed_fails()) {
            rep.check(false, line);
        } else {
            rep.info(line + "; the drives rode through it");
        }
    }
    double min_pad = 1e9;
    const int from = std::max(rec_.hold_cycle, 0);
    const int to = rec_.drop_cycle >= 0 ? std::max(from, rec_.drop_cycle - 200) : rec_.size();
    for (int i = from; i < to && i < rec_.size(); ++i) {
        min_pad = std::min({min_pad, rec_.samples[i].truth.n[0], rec_.samples[i].truth.n[1]});
    }
    if (min_pad > 1e8) {
        min_pad = 0;
    }
    const bool dropped = rec_.drop_cycle >= 0;
    for (const auto &kv : foreign_.counts()) {
        rep.info(std::to_string(kv.second) + " x " + kv.first + ": ignored");
    }
    if (stale_ > 0 && missed_ == 0) {
        rep.info(std::to_string(stale_) + " commands came a cycle late and were discarded");
    }
    if (!sc_.kind->loses_grasp()) {
        if (dropped) {
            rep.check(false, "the payload was dropped");
        }
        if (rec_.fault_cycle >= 0) {
            rep.check(false, "the controller went to FAULT");
        }
    }
    const bool passed = rep.passed() && !gave_up_ && !refused;
    nlohmann::json j;
    j["scenario"] = sc_.name;
    j["kind"] = sc_.kind->name();
    j["passed"] = passed;
    j["numeric"] = numeric_;
    j["controller"] = {{"kind", o_.controller}, {"build", external_build_}};
    if (silent_from_ >= 0 && o_.controller != "spawn" && missed_in_row_ >= kSilentCycles) {
        j["controller"]["silent_from_cycle"] = silent_from_;
    }
    const std::string bus = o_.controller == "qemu" ? "qemu:mps2-an386 SLCAN/Ethernet" : o_.bus;
    j["bus"] = bus;
    j["sim_s"] = rec_.size() * kPeriod;
    j["wall_s"] = wall_s;
    j["cycles"] = rec_.size();
    j["missed_cycles"] = missed_;
    j["payload_dropped"] = dropped;
    j["min_pad_force_n"] = min_pad;
    j["drive_timeout_cycle"] = timeout_cycle_;
    j["firmware_exit"] = fw_status;
    j["final_mode"] = name_or(tandem_proto_hb_ctrl_state_name(mode_), "none");
    j["refused"] = refused;
    j["refusals"] = rec_.refusals;
    j["stale_commands"] = stale_;
    j["foreign_frames"] = foreign_.counts();
    j["lockstep"] = {{"missed", missed_}, {"first_missed", first_missed_}, {"last_missed", last_missed_},
                     {"in_step_from", in_step_from_}, {"late_after_in_step", stale_after_}};
    j["solver_messages"] = plant_.solver_messages();
    j["derived"] = derived;
    j["figures"] = rep.figures();
    j["log_lost"] = log_lost;
    j["timing"] = timing_.json(o_.sched);
    j["node_instructions"] = node_instructions(link_->node_costs());
    if (!write_report(j, log_lost)) {
        return TANDEM_EXIT_BROKE;
    }
    std::FILE *const out = text_out();
    std::fprintf(out, "\n%s: %s  (%s build, bus %s)\n", sc_.name.c_str(),
                 passed ? "PASSED" : refused ? "REFUSED" : "FAILED", numeric_.c_str(), bus.c_str());
    std::fprintf(out, "  %.3f s simulated in %.3f s wall, %d cycles, %d missed, payload %s, min pad force %.2f N\n",
                rec_.size() * kPeriod, wall_s, rec_.size(), missed_, dropped ? "DROPPED" : "held", min_pad);
    for (const auto &l : rep.lines()) {
        std::fprintf(out, "%s\n", l.c_str());
    }
    if (o_.realtime) {
        std::fprintf(out, "%s (%s)\n", timing_.line().c_str(), o_.sched.c_str());
    }
    if (!j["node_instructions"].is_null()) {
        const auto &ni = j["node_instructions"];
        std::fprintf(out, "  node  %.0f instructions a cycle on the emulated Cortex-M4 (p99 %.0f, max %.0f; %d cycles)\n",
                     ni["mean"].get<double>(), ni["p99"].get<double>(), ni["max"].get<double>(), ni["cycles"].get<int>());
    }
    if (plant_.solver_messages() > 0) {
        std::fprintf(out, "  note  ODE's solver complained %ld times (first: %s); the run went on\n", plant_.solver_messages(),
                    plant_.first_solver_message().c_str());
    }
    if (!cli::stdout_flushed()) {
        std::fprintf(stderr, "tandem_hil: the run's text did not all reach stdout (%s)\n", std::strerror(errno));
        return TANDEM_EXIT_BROKE;
    }
    if (gave_up_ || missed_fails() || interrupted_ || !log_lost.empty()) {
        return TANDEM_EXIT_BROKE;
    }
    if (refused) {
        return TANDEM_EXIT_REFUSED;
    }
    return passed ? TANDEM_EXIT_OK : TANDEM_EXIT_FAILED;
}

}  // namespace tandem
