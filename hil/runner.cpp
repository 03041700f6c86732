#include "runner.hpp"

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <thread>

#include "param_file.hpp"
#include "tandem_exit.h"
#include "timing.hpp"

extern "C" {
#include "decimal.h"
#include "tandem_params_all.h"
#include "tandem_proto.h"
#include "tandem_proto_meta.h"
}

namespace tandem {

Runner::Runner(const RunOptions &o, Params &p, const Scenario &sc)
    : o_(o), p_(p), sc_(sc), log_(o.log, o.lcm_url), plant_(p), nodes_(p, plant_), faults_(p), rec_(p),
      numeric_(o.numeric)
{
}

void Runner::event(const std::string &kind, const std::string &text) { event_to(o_.quiet ? nullptr : text_out(), kind, text); }

void Runner::event_to(std::FILE *out, const std::string &kind, const std::string &text)
{
    log_.event(utime_, kind, text);
    if (out) {
        std::fprintf(out, "  t=%7.3f s  %-8s %s\n", cycle_ * kPeriod, kind.c_str(), text.c_str());
    }
}

void Runner::host_cmd(int opcode, int index, double value)
{
    int32_t m = 0;
    int8_t e = 0;
    if (!decimal_parse(dec(value).c_str(), &m, &e)) {
        throw std::runtime_error("not a number for a host command: " + dec(value));
    }
    const int seq = seq_++ & 0xF;
    pending_[seq] = {opcode, index, cycle_, value, "", ++fresh_};
    // the run's host is the configured host node
    outbox_.push_back(host_cmd_frame(opcode, seq, index, m, e, (int)std::lround(p_.get("ctl.host_node"))));
    outbox_.push_back(auth_->mac_frame(outbox_.back(), TANDEM_PROTO_HOST_CMD_MAC_FRAME_ID, fresh_));
}

void Runner::move(double distance, bool insert)
{
    host_cmd(insert ? TANDEM_PROTO_HOST_CMD_OPCODE_INSERT_CHOICE : TANDEM_PROTO_HOST_CMD_OPCODE_MOVE_CHOICE, 0,
             distance);
}

void Runner::step(double distance) { host_cmd(TANDEM_PROTO_HOST_CMD_OPCODE_STEP_CHOICE, 0, distance); }

void Runner::param_write(const std::string &name, double value)
{
    const tandem_param_info_t *pi = param_info(name);
    if (!pi || pi->fw_index < 0) {
        throw std::runtime_error("not a firmware parameter: " + name);
    }
    host_cmd(TANDEM_PROTO_HOST_CMD_OPCODE_PARAM_WRITE_CHOICE, pi->fw_index, value);
}

void Runner::external_force(double newtons)
{
    if (o_.rig) {  // a rig's host cannot push: its operator does, told here (--quiet or not)
        const std::string text = strf("push the payload with %g N along the rail now and hold it to the end (a "
                                      "hand, a weight over a pulley): the rig measures the response", newtons);
        event_to(stderr, "operator", text);
        return;
    }
    plant_.set_external_force(newtons);
}

void Runner::pad_friction(double mu) { plant_.set_pad_friction(mu); }

bool Runner::at_rest(int cycle) const
{
    const int from = std::max(0, cycle - cycles(kRestWindow)), to = std::min(cycle, rec_.size());
    if (o_.rig) {
        // the payload sensor's noise (micrometres) spans the band: at rest where the window's two halves
        // have the same mean within it
        const int mid = (from + to) / 2;
        double a = 0, b = 0;
        for (int k = from; k < to; ++k) {
            (k < mid ? a : b) += rec_.samples[k].sensed_xm;
        }
        return to - from >= 2 && std::fabs(a / (mid - from) - b / (to - mid)) <= kRestBand;
    }
    double lo = 1e9, hi = -1e9;
    for (int k = from; k < to; ++k) {
        lo = std::min(lo, rec_.samples[k].truth.x_m);
        hi = std::max(hi, rec_.samples[k].truth.x_m);
    }
    return hi - lo <= kRestBand;
}

bool Runner::host_phase(int cycle)
{
    if (o_.plant_only) {
        return plant_phase(cycle);
    }
    if (o_.realtime) {
        std::this_thread::sleep_until(wall0_ + std::chrono::microseconds(utime_));
    }
    const double kill_at = p_.get("scenario.kill_at");
    if (kill_at >= 0 && !killed_ && cycle * kPeriod >= kill_at) {
        link_->kill_firmware();
        killed_ = true;
        event("fault", "firmware process killed (scenario.kill_at)");
    }
    faults_.tick(cycle, plant_, [this](const std::string &t) { event("fault", t); });
    if (!grasp_sent_ && cycle >= cycles(kGraspAt)) {  // (a rig's cycle may skip a lost SYNC's)
        grasp_sent_ = true;
        host_cmd(TANDEM_PROTO_HOST_CMD_OPCODE_MODE_CHOICE, 0, TANDEM_PROTO_HB_CTRL_STATE_GRASP_CHOICE);
        event("scenario", "grasp requested");
    }
    if (refused_cycle_ >= 0 && cycle >= refused_cycle_ + cycles(kAfterRefusal)) {
        return false;  // refused up front: nothing more will happen
    }
    const int hold = rec_.hold_cycle;
    if (hold >= 0 && !stand_removed_ && !o_.rig && cycle >= hold + cycles(kStandAfterHold)) {
        plant_.remove_stand();
        stand_removed_ = true;
        event("scenario", "stand removed: friction alone holds the payload");
    }
    // the action: once the stand has gone for a while and the payload rests
    // (a slow payload loop takes longer), at the latest kActLatest after HOLD
    if (hold >= 0 && rec_.action_cycle < 0 && cycle >= hold + cycles(kActAfterHold) &&
        (at_rest(cycle) || cycle >= hold + cycles(kActLatest))) {
        if (!at_rest(cycle)) {
            event("scenario", strf("the payload has not come to rest %g s after the grasp; acting anyway", kActLatest));
        }
        // the reference every commanded move starts from: where the payload rests
        auto xs = rec_.slice(cycle - cycles(kRestWindow), cycle, [this](const Sample &s, int) { return rest_position(s); });
        double sum = 0;
        for (double x : xs) {
            sum += x;
        }
        rec_.rest_x = sum / xs.size();
        rec_.target.rest(rec_.rest_x);
        rec_.action_cycle = cycle;
        if (!scenario_refusal.empty()) {
            rec_.refusals.push_back("refused (the scenario, on this testbed): " + scenario_refusal);
            event("refused", rec_.refusals.back());
            refused_cycle_ = cycle;
            return false;
        }
        action_ = sc_.kind->act(*this, p_, rec_.rest_x);
        end_cycle_ = cycle + cycles(action_->duration_s());
    } else if (rec_.action_cycle >= 0) {
        since_action_ = cycle - rec_.action_cycle;
        action_->tick(*this, p_);
    }
    if (hold < 0 && cycle > cycles(kHoldDeadline) && refused_cycle_ < 0) {
        event("fault", strf("the grasp did not reach HOLD within %g s", kHoldDeadline));
        gave_up_ = true;
        return false;
    }
    return !(end_cycle_ >= 0 && cycle >= end_cycle_);
}

void Runner::bus_out(int cycle)
{
    std::vector<hal_can_frame_t> tx;
    tx.swap(outbox_);
    uint8_t buf[8];
    struct tandem_proto_sync_t s {(uint8_t)(cycle & 0xFF)};
    tx.push_back(make_frame(TANDEM_PROTO_SYNC_FRAME_ID, buf, tandem_proto_sync_pack(buf, &s, sizeof buf)));
    std::vector<hal_can_frame_t> fb = nodes_.sample(cycle);
    const bool withheld = faults_.filter(cycle, fb, [this](const std::string &t) { log_.event(utime_, "inject", t); });
    tx.insert(tx.end(), fb.begin(), fb.end());
    if (withheld) {
        // the lock-step master's deadline: the controller steps with what it has
        struct tandem_proto_sync_end_t e {(uint8_t)(cycle & 0xFF)};
        tx.push_back(make_frame(TANDEM_PROTO_SYNC_END_FRAME_ID, buf, tandem_proto_sync_end_pack(buf, &e, sizeof buf)));
    }
    timing_.sync_sent(std::chrono::steady_clock::now(), wall0_ + std::chrono::microseconds(utime_));
    link_->send_all(tx);
    for (auto &f : tx) {
        log_.frame(utime_, f, 0);
    }
}

ControllerOutput Runner::bus_in(int cycle)
{
    ControllerOutput out;
    if (!link_->firmware_gone()) {
        int timeout_ms = o_.cycle_timeout_ms;
        if (o_.realtime) {
            // the drives' deadline: the command is due before the next cycle starts on the wall clock; one that
            // misses it is missed, as on a real bus: the drives go on with their last command (and disable
            // themselves after plant.cmd_timeout cycles without one), the late one is discarded when it comes
            const auto due = wall0_ + std::chrono::microseconds(utime_ + kPeriodUs);
            const auto left = std::chrono::duration_cast<std::chrono::microseconds>(due - std::chrono::steady_clock::now());
            timeout_ms = std::max(1, (int)((left.count() + 999) / 1000));
        }
        if (link_->wait_command(out, timeout_ms, cycle & 0xFF)) {
            timing_.command_in(std::chrono::steady_clock::now());
        }
    }
    stale_ += out.stale;
    if (last_missed_ >= 0 && in_step_from_ >= 0) {
        stale_after_ += out.stale;
    }
    if (o_.plant_only) {
        plant_frames(cycle, out);
        return out;
    }
    foreign_.cycle_starts(cycle & 0xFF);
    for (auto &f : out.frames) {
        log_.frame(utime_, f, 1);
        on_controller_frame(cycle, f);
    }
    if (out.command) {
        missed_in_row_ = 0;
    }
    if (!out.command && g_stop_signal) {
        // stopped by a signal while waiting: the run ends at this cycle, no deadline was missed
    } else if (!out.command) {
        if (++missed_ == 1 || !o_.realtime) {
            const std::string text = "no command from the controller in cycle " + std::to_string(cycle);
            missed_ == 1 ? event("fault", text) : log_.event(utime_, "fault", text);
        }
        first_missed_ = first_missed_ < 0 ? cycle : first_missed_;
        if (++missed_in_row_ == 1) {
            silent_from_ = cycle;
        }
        last_missed_ = cycle;
        in_step_from_ = -1;
    } else if (last_missed_ >= 0 && in_step_from_ < 0) {
        in_step_from_ = cycle;  // this cycle's command answered this cycle's SYNC: in step again
        const std::string text = "in step again from cycle " + std::to_string(cycle) + " (" + std::to_string(missed_) +
                                 " cycles missed so far, " + std::to_string(stale_) + " late commands discarded)";
        if (o_.realtime) {
            log_.event(utime_, "fault", text);  // ridden through: logged, not said each time (the report sums up)
        } else {
            event("fault", text);
        }
    }
    return out;
}

void Runner::physics(int cycle)
{
    // the plant over [t_n, t_n+1] with the command that arrived last cycle, then the new one
    const auto t0 = std::chrono::steady_clock::now();
    plant_.step(kPeriod);
    timing_.physics(std::chrono::steady_clock::now() - t0);
    if (nodes_.boundary() && timeout_cycle_ < 0) {
        timeout_cycle_ = cycle;
        event("fault", "drives heard no command for " + dec(p_.get("plant.cmd_timeout")) +
                           " cycles and disabled themselves");
    }
}

void Runner::record(int cycle, const ControllerOutput &out)
{
    const Truth t = plant_.truth();
    Sample s{(cycle + 1) * kPeriod, t, out.command, mode_, fault_, {nodes_.enabled(0), nodes_.enabled(1)},
             {nodes_.sensed_defl(0), nodes_.sensed_defl(1)}, nodes_.sensed_xm()};
    rec_.samples.push_back(s);
    if (t.dropped && rec_.drop_cycle < 0) {
        rec_.drop_cycle = cycle;
        event("plant", "payload dropped");
    }
    const int64_t ut = utime_ + kPeriodUs;
    if (out.have_trace) {
        log_.trace(ut, out.trace);
    }
    log_.truth(ut, cycle, t, nodes_.enabled(0), nodes_.enabled(1));
}

volatile sig_atomic_t g_stop_signal = 0;

namespace {
void on_stop_signal(int sig) { g_stop_signal = sig; }
}  // namespace

int Runner::run()
{
    struct sigaction sa = {};
    sa.sa_handler = on_stop_signal;
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
    // the firmware's parameters: the run's ctl.* and model.* values
    bool booted = false;
    if (o_.rig) {
        return start_external() ? rig_loop() : TANDEM_EXIT_REFUSED;
    } else if (o_.plant_only) {
        LinkOptions lo;
        lo.bus = o_.bus;
        lo.external = true;
        link_ = open_link(lo);
        booted = true;
        event("plant", "the testbed's drives, sensor node and SYNC master on " + o_.bus + ", 1 kHz on the wall clock");
    } else if (o_.controller == "external" || o_.controller == "qemu") {
        if (!start_external()) {
            return TANDEM_EXIT_REFUSED;
        }
        booted = true;
    } else {
        const ParamsHandoff params("tandem_fw_params", p_.firmware_file_text());
        key_ = load_bus_key(o_.key_path, true);
        auth_ = std::make_unique<FrameAuth>(key_, run_session(p_.get("plant.seed")));
        LinkOptions lo{o_.bus, o_.numeric, o_.firmware_dir, params.path(),
                       o_.trace == 1 || (o_.trace < 0 && (!o_.log.empty() || !o_.lcm_url.empty())), &key_,
                       auth_->session()};
        lo.lockstep = !o_.realtime;
        link_ = open_link(lo);
        booted = link_->wait_boot(10000);
    }
    if (!booted) {
        throw std::runtime_error("the controller did not come up on bus '" + o_.bus + "' within 10 s");
    }
    log_.params(p_);
    if (!o_.plant_only) {
        event("scenario", sc_.name + " (" + sc_.kind->name() + "): " + sc_.description);
    }
    for (const auto &d : derived) {
        event("derived", d);
    }
    wall0_ = std::chrono::steady_clock::now();
    for (cycle_ = 0;; ++cycle_) {
        utime_ = cycle_ * kPeriodUs;
        if (!host_phase(cycle_)) {
            break;
        }
        bus_out(cycle_);
        const ControllerOutput out = bus_in(cycle_);
        physics(cycle_);
        record(cycle_, out);
        timing_.cycle_done(std::chrono::steady_clock::now(), wall0_ + std::chrono::microseconds(utime_ + kPeriodUs));
        if (!o_.plant_only && timeout_cycle_ >= 0 && cycle_ > timeout_cycle_ + 200) {
            break;  // the drives are off; nothing more to learn
        }
        if (o_.controller != "spawn" && !o_.realtime && missed_in_row_ >= kSilentCycles) {
            event("fault", strf("the controller stopped answering: no command since cycle %d (t = %.3f s)",
                                silent_from_, silent_from_ * kPeriod));
            break;  // lock-step with a controller that is gone: each further cycle would only wait it out
        }
        if (g_stop_signal) {  // SIGINT or SIGTERM: the run ends here, its report and log written
            interrupted_ = g_stop_signal;
            event("fault", std::string("interrupted by ") + (g_stop_signal == SIGINT ? "SIGINT" : "SIGTERM") +
                               " at cycle " + std::to_string(cycle_));
            break;
        }
    }
    const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0_).count();
    if (o_.plant_only) {
        link_->finish();
        return plant_report(wall_s);
    }
    return report(wall_s, link_->finish());
}

}  // namespace tandem
