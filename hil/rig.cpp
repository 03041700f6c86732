// rig.cpp - `tandem_hil rig`: the HIL's host role alone, against a live controller on a real testbed. No
// plant, no SYNC of its own: each cycle runs from one of the bus's SYNCs to the next, the scenario's
// commands go through the controller's pre-flight as in any run, and the verdict comes from what the bus
// shows (docs/hil.md "A real rig"): the commands accepted, no fault, the payload there and gripped by what
// the tip sensors say, the deflections inside their limit, and the kind's own figure where the sensors
// can give it (step-force: the compliance). A recording is left as a bench would make it: a candump -l
// capture of every frame (./tandem calibrate reads it) and, with --log, the run's LCM log.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>

#include "cli.hpp"
#include "derive.hpp"
#include "judge.hpp"
#include "runner.hpp"
#include "tandem_exit.h"
#include "timing.hpp"

extern "C" {
#include "tandem_proto.h"
#include "tandem_proto_meta.h"
}

namespace tandem {

namespace {

// a plant node's frame (the SYNC master's deadline among them): the rig reads it, nobody answers it
bool plant_frame(uint32_t id)
{
    return id == TANDEM_PROTO_SYNC_END_FRAME_ID || id == TANDEM_PROTO_DRIVE1_FB_FRAME_ID ||
           id == TANDEM_PROTO_DRIVE2_FB_FRAME_ID || id == TANDEM_PROTO_SENSORS_FRAME_ID ||
           id == TANDEM_PROTO_HB_DRIVE1_FRAME_ID || id == TANDEM_PROTO_HB_DRIVE2_FRAME_ID ||
           id == TANDEM_PROTO_HB_SENSORS_FRAME_ID;
}

// The rig waits this long for a SYNC before it takes the bus's SYNC master for stopped; a controller that
// sends no command for kRigSilentCycles cycles in a row is taken for gone (on a loaded host a command may
// come a cycle late, so the rig's window is wider than a lock-step run's).
constexpr int kSyncTimeoutMs = 500;
constexpr int kRigSilentCycles = 100;
// the SYNCs a rig may find lost between two it reads beyond what the wall clock says went by (frames read in
// a burst after a stall)
constexpr int kSyncSlack = 5;

}  // namespace

// one line of a candump -l capture, stamped with the wall clock as candump stamps it
void Runner::capture(const hal_can_frame_t &f)
{
    if (!capture_) {
        return;
    }
    timespec ts{};
    clock_gettime(CLOCK_REALTIME, &ts);
    char data[17] = {0};
    for (int i = 0; i < f.dlc && i < 8; ++i) {
        std::snprintf(data + 2 * i, 3, "%02X", f.data[i]);
    }
    const std::string iface = o_.bus.rfind("socketcan:", 0) == 0 ? o_.bus.substr(10) : "hub0";
    std::fprintf(capture_, "(%ld.%06ld) %s %03X#%s\n", (long)ts.tv_sec, ts.tv_nsec / 1000, iface.c_str(),
                 (unsigned)f.id, data);
}

void Runner::rig_send()
{
    std::vector<hal_can_frame_t> tx;
    tx.swap(outbox_);
    link_->send_all(tx);
    for (const auto &f : tx) {
        capture(f);
        log_.frame(utime_, f, 0);
    }
}

int Runner::rig_loop()
{
    if (!o_.capture.empty() && !(capture_ = std::fopen(o_.capture.c_str(), "w"))) {
        throw std::runtime_error("cannot write the capture '" + o_.capture + "'");
    }
    log_.params(p_);
    event("scenario", sc_.name + " (" + sc_.kind->name() + "): " + sc_.description);
    for (const auto &d : derived) {
        if (d.rfind("fault.", 0) != 0) {  // (what a simulated fault would take: none on a rig)
            event("derived", d);
        }
    }
    event("rig", "each cycle from the bus's SYNC to the next on " + o_.bus +
                     "; judged from the bus alone (no plant truth)");
    wall0_ = std::chrono::steady_clock::now();
    auto last_sync = wall0_;
    std::vector<hal_can_frame_t> frames;
    int cycle = -1, counter = -1;
    for (bool go = true; go;) {
        hal_can_frame_t f{};
        const int r = link_->recv(f, 50);
        const auto now = std::chrono::steady_clock::now();
        if (r < 0) {
            bus_broke_ = "the bus went away";
            event("fault", bus_broke_);
            break;
        }
        if (g_stop_signal) {
            interrupted_ = g_stop_signal;
            event("fault", std::string("interrupted by ") + (g_stop_signal == SIGINT ? "SIGINT" : "SIGTERM") +
                               " at cycle " + std::to_string(cycle));
            break;
        }
        if (now - last_sync > std::chrono::milliseconds(kSyncTimeoutMs)) {  // (other nodes' heartbeats go on)
            bus_broke_ = strf("no SYNC on %s for %d ms: the testbed's SYNC master stopped (or was never there)",
                              o_.bus.c_str(), kSyncTimeoutMs);
            event("fault", bus_broke_);
            break;
        }
        if (r == 0) {
            continue;
        }
        capture(f);
        if (f.id != TANDEM_PROTO_SYNC_FRAME_ID || f.dlc < 1) {
            frames.push_back(f);
            log_.frame(utime_, f, plant_frame(f.id) ? 0 : 1);
            continue;
        }
        if (cycle >= 0) {
            // the counter moves on by one a period: a SYNC lost on the way (a busy adapter) makes it more, and
            // its cycles go by with the sample of the cycle they merged into; one that stands still or jumps
            // past what the wall clock allows is another master's, or a master that restarted
            const int step = (f.data[0] - counter) & 0xFF;
            const auto periods = std::chrono::duration_cast<std::chrono::microseconds>(now - last_sync).count() /
                                 kPeriodUs;
            if (step == 0 || step > periods + kSyncSlack) {
                bus_broke_ = strf("the SYNC counter went from %d to %d in %.1f ms: another SYNC master on the bus, "
                                  "or the master restarted", counter, f.data[0],
                                  std::chrono::duration<double, std::milli>(now - last_sync).count());
                event("fault", bus_broke_);
                break;
            }
            go = rig_cycle(cycle, frames);
            for (int k = 1; k < step; ++k) {
                rec_.samples.push_back(rec_.samples.back());
                ++syncs_lost_;
            }
            cycle += step;
        } else {
            cycle = 0;
            sync_offset_ = f.data[0];
        }
        counter = f.data[0];
        last_sync = now;
        frames.clear();
        cycle_ = cycle;
        utime_ = (int64_t)cycle * kPeriodUs;
        log_.frame(utime_, f, 0);
    }
    const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0_).count();
    link_->finish();
    return rig_report(wall_s);
}

// the cycle's frames: the sensors' sample, the controller's command and replies; then the host's phase
bool Runner::rig_cycle(int cycle, const std::vector<hal_can_frame_t> &frames)
{
    foreign_.cycle_starts((uint8_t)((cycle + sync_offset_) & 0xFF));
    Sample s{(cycle + 1) * kPeriod, Truth{}, false, 0, 0, {false, false}, {0, 0}, 0};
    s.sensors = s.present = false;
    for (const auto &f : frames) {
        if (f.id == TANDEM_PROTO_SENSORS_FRAME_ID) {
            struct tandem_proto_sensors_t m;
            if (tandem_proto_sensors_unpack(&m, f.data, f.dlc) == 0) {
                s.sensed_defl[0] = m.defl1 * TANDEM_PROTO_SENSORS_DEFL1_SCALE;
                s.sensed_defl[1] = m.defl2 * TANDEM_PROTO_SENSORS_DEFL2_SCALE;
                s.sensed_xm = m.payload_pos * TANDEM_PROTO_SENSORS_PAYLOAD_POS_SCALE;
                s.sensors = m.defl_ok && m.pos_ok;
                s.present = m.payload_present;
            }
        } else if (f.id == TANDEM_PROTO_DRIVE1_FB_FRAME_ID || f.id == TANDEM_PROTO_DRIVE2_FB_FRAME_ID) {
            struct tandem_proto_drive1_fb_t d;
            if (tandem_proto_drive1_fb_unpack(&d, f.data, f.dlc) == 0) {
                s.drive_enabled[f.id == TANDEM_PROTO_DRIVE2_FB_FRAME_ID] = d.enabled;
            }
        } else if (!plant_frame(f.id) && on_controller_frame(cycle, f)) {
            s.command = true;
        }
    }
    s.mode = mode_;
    s.fault = fault_;
    if (!s.sensors && rec_.size() > 0) {
        s.sensed_defl[0] = rec_.samples.back().sensed_defl[0];  // held, not judged (the sensor's silence is)
        s.sensed_defl[1] = rec_.samples.back().sensed_defl[1];
        s.sensed_xm = rec_.samples.back().sensed_xm;
        s.present = rec_.samples.back().present;
    }
    rec_.samples.push_back(s);
    commands_ += s.command;
    commands_missing_ = s.command ? 0 : commands_missing_ + 1;
    sensors_missing_ = s.sensors ? 0 : sensors_missing_ + 1;
    if (sensors_missing_ == kSilentCycles && sensors_silent_from_ < 0) {
        sensors_silent_from_ = cycle - kSilentCycles + 1;
        event("fault", strf("the payload sensor went silent from cycle %d (t = %.3f s): the rig cannot see the "
                            "payload, and claims nothing from here", sensors_silent_from_, sensors_silent_from_ * kPeriod));
    }
    if (commands_missing_ == kRigSilentCycles && rec_.hold_cycle >= 0) {
        silent_from_ = cycle - kRigSilentCycles + 1;
        bus_broke_ = strf("the controller stopped answering: no command from cycle %d (t = %.3f s) on", silent_from_,
                          silent_from_ * kPeriod);
        event("fault", bus_broke_);
        return false;
    }
    if (sensors_silent_from_ >= 0) {
        return cycle < sensors_silent_from_ + cycles(kAfterRefusal);  // nothing more is commanded
    }
    const bool go = host_phase(cycle);
    rig_send();
    return go;
}

// The rig's verdict, from the bus (it returns the least grip it saw): the grasp kept (the sensor sees the
// payload; each pad presses it, by its spring's deflection and the model's stiffness, with at least what
// friction needs to carry it), the deflections inside ctl's limit; then the kind's own (Kind::judge_on_rig).
double Runner::rig_judge(Report &rep) const
{
    const Testbed t(p_);
    const int n = rec_.size(), hold = rec_.hold_cycle;
    const double need = p_.get("model.m_payload") * p_.get("model.gravity") / (2 * p_.get("model.mu"));
    double grip = 1e9, defl = 0;
    int absent = -1;
    for (int k = std::max(hold, 0); k < n; ++k) {
        const Sample &s = rec_.samples[k];
        defl = std::max({defl, std::fabs(s.sensed_defl[0]), std::fabs(s.sensed_defl[1])});
        if (!s.present && absent < 0) {
            absent = k;
        }
        if (k + kSensorMean <= n && k >= hold + cycles(kStandAfterHold)) {
            double f[2] = {0, 0};
            for (int j = k; j < k + kSensorMean; ++j) {
                for (int i = 0; i < 2; ++i) {
                    f[i] += t.k[i] * std::fabs(rec_.samples[j].sensed_defl[i]) / kSensorMean;
                }
            }
            grip = std::min({grip, f[0], f[1]});
        }
    }
    grip = grip > 1e8 ? 0 : grip;
    rep.check(absent < 0, absent < 0 ? std::string("the payload sensor saw the payload throughout")
                                     : strf("the payload sensor lost the payload at t = %.3f s", absent * kPeriod));
    rep.check(grip >= need, strf("grip by the deflections: each pad pressed with %.2f N at least (friction needs "
                                 "%.2f N: model.m_payload g / (2 model.mu))", grip, need));
    rep.check(defl <= t.defl_limit, strf("largest spring deflection %.3f mm (limit %.3f mm)", defl * 1e3,
                                         t.defl_limit * 1e3));
    if (!pending_.empty()) {
        rep.check(false, strf("%zu host command(s) never answered", pending_.size()));
    }
    sc_.kind->judge_on_rig(rec_, Checks(sc_.checks), rep);
    return grip;
}

int Runner::rig_report(double wall_s)
{
    std::string capture_lost;
    if (capture_) {
        const bool flushed = std::fflush(capture_) == 0 && !std::ferror(capture_);
        if (std::fclose(capture_) != 0 || !flushed) {
            capture_lost = "the capture '" + o_.capture + "' was not written whole";
        }
        capture_ = nullptr;
    }
    Report rep;
    const bool refused = refused_cycle_ >= 0, silent = sensors_silent_from_ >= 0;
    double grip = 0;
    if (silent) {
        rep.check(false, strf("the payload sensor went silent from t = %.3f s: nothing is claimed",
                              sensors_silent_from_ * kPeriod));
    } else if (!gave_up_ && rec_.action_cycle >= 0 && !refused) {
        grip = rig_judge(rep);
    }
    bus_checks(rep);
    if (gave_up_) {
        rep.check(false, strf("the grasp did not reach HOLD within %g s", kHoldDeadline));
    }
    if (!silent) {
        rep.check(rec_.fault_cycle < 0, rec_.fault_cycle < 0 ? std::string("no fault on the controller's heartbeat")
                                                              : strf("the controller reported a fault at t = %.3f s",
                                                                     rec_.fault_cycle * kPeriod));
    }
    if (!bus_broke_.empty()) {
        rep.check(false, bus_broke_);
    }
    std::string log_lost = log_.finish();
    log_lost += (log_lost.empty() || capture_lost.empty() ? "" : "; ") + capture_lost;
    if (!log_lost.empty()) {
        rep.check(false, log_lost);
    }
    if (syncs_lost_ > 0) {
        rep.info(strf("%d SYNC(s) lost on the way: their cycles took the next one's sample", syncs_lost_));
    }
    const bool passed = rep.passed() && !gave_up_ && !refused && bus_broke_.empty() && rec_.size() > 0;
    nlohmann::json j;
    j["scenario"] = sc_.name;
    j["kind"] = sc_.kind->name();
    j["passed"] = passed;
    j["rig"] = true;
    j["numeric"] = numeric_;
    j["controller"] = {{"kind", "rig"}, {"build", external_build_}};
    if (silent_from_ >= 0) {
        j["controller"]["silent_from_cycle"] = silent_from_;
    }
    j["bus"] = o_.bus;
    j["capture"] = o_.capture;
    j["cycles"] = rec_.size();
    j["wall_s"] = wall_s;
    j["commands"] = commands_;
    j["min_grip_n"] = grip;
    j["syncs_lost"] = syncs_lost_;
    j["sensors_silent_from_cycle"] = silent ? nlohmann::json(sensors_silent_from_) : nlohmann::json(nullptr);
    j["final_mode"] = name_or(tandem_proto_hb_ctrl_state_name(mode_), "none");
    j["refused"] = refused;
    j["refusals"] = rec_.refusals;
    j["foreign_frames"] = foreign_.counts();
    j["derived"] = derived;
    j["figures"] = rep.figures();
    j["log_lost"] = log_lost;
    if (!write_report(j, log_lost)) {
        return TANDEM_EXIT_BROKE;
    }
    std::FILE *const out = text_out();
    std::fprintf(out, "\n%s on the rig: %s  (%s build, bus %s)\n", sc_.name.c_str(),
                 passed ? "PASSED" : refused ? "REFUSED" : "FAILED", numeric_.c_str(), o_.bus.c_str());
    std::fprintf(out, "  %d cycles in %.3f s, %d with a command; the controller ends in %s%s\n", rec_.size(), wall_s,
                 commands_, name_or(tandem_proto_hb_ctrl_state_name(mode_), "no mode heard"),
                 mode_ == TANDEM_PROTO_HB_CTRL_STATE_HOLD_CHOICE || mode_ == TANDEM_PROTO_HB_CTRL_STATE_SAFE_HOLD_CHOICE
                     ? ", still holding the payload (./tandem ctl --bus URL release, then idle)"
                     : "");
    for (const auto &l : rep.lines()) {
        std::fprintf(out, "%s\n", l.c_str());
    }
    if (!o_.capture.empty()) {
        std::fprintf(out, "  capture  %s (candump -l; ./tandem calibrate reads it)\n", o_.capture.c_str());
    }
    if (!bus_broke_.empty() || interrupted_ || !log_lost.empty() || rec_.size() == 0) {
        return TANDEM_EXIT_BROKE;
    }
    if (refused) {
        return TANDEM_EXIT_REFUSED;
    }
    return passed ? TANDEM_EXIT_OK : TANDEM_EXIT_FAILED;
}

}  // namespace tandem
