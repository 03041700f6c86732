// runner.hpp - one HIL run: the controller on its bus, the ODE testbed as the
// plant-side nodes, and the scenario host, in lock-step (or paced by the wall
// clock). Each cycle goes through the same phases:
//   host      the scenario host's requests: grasp, stand removal, the action
//   bus out   host frames, SYNC, the plant nodes' feedback
//   bus in    the controller's frames of this cycle (command, replies, heartbeat)
//   physics   the plant over one period, the drives take the new command
//   record    the cycle's sample and log entries
// then the scenario kind judges the record.
#pragma once

#include <chrono>
#include <deque>
#include <functional>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "cli.hpp"
#include "cycle_timing.hpp"
#include "derive.hpp"
#include "faults.hpp"
#include "foreign.hpp"
#include "link.hpp"
#include "nodes.hpp"
#include "params.hpp"
#include "plant.hpp"
#include "record.hpp"
#include "scenario.hpp"
#include "telemetry.hpp"

namespace tandem {

struct RunOptions {
    std::string scenario_path, bus = "hub", numeric = "float", log, report, firmware_dir, params_file;
    std::string lcm_url;  // publish the log's messages live here too
    std::string controller = "spawn";  // spawn: the HIL starts the host build; external: the one on --bus;
                                       // qemu: the Cortex-M4 image on QEMU's mps2-an386 (qemu_link.cpp)
    std::string image;                 // --controller qemu: the image
    std::string key_path;  // the bus key (auth.hpp; empty: tandem_key.h's default, created on first use)
    std::string report_option = "--json";  // the name the report's option was given by (--json or --report)
    bool model_nominal = false;  // --model nominal
    bool realtime = false, quiet = false;
    bool plant_only = false;   // tandem_hil plant: plant nodes and SYNC master only (plant_run.cpp)
    bool rig = false;          // tandem_hil rig: the host alone on a live testbed, on the bus's SYNC (rig.cpp)
    std::string capture;       // ... a candump -l capture of the bus as the rig saw it
    double push_n = 0, push_after_s = -1;  // tandem_hil plant --push F@T: an operator's sustained push (plant_run.cpp)
    double duration_s = 0;     // ... for this long (0: until SIGINT or SIGTERM)
    int trace = -1;  // the host build's debug trace: 1 on, 0 off, -1 with --log only
    int cycle_timeout_ms = 1000;
    std::string sched = "lock-step";  // --realtime: the scheduling class and memory locking got (main.cpp)
};

// the PIL board's instruction counts per cycle as the report gives them (runner_external.cpp)
nlohmann::json node_instructions(const std::string &raw);

// whether a file can be written, tried without harm (main.cpp)
bool writable(const std::string &path);
// what can be known bad before a run is refused before it (exit 2, nothing lost): the bus named, the
// firmware that a process bus starts, and the report and log files, which are written once here (a
// writable() check) so that a path that cannot be written (a folder, /dev/full) fails now, not at the end
void check_run_options(const RunOptions &o);
void check_outputs(const RunOptions &o);

// what tandem_hil run's and rig's command lines share (run_cli.cpp): an option of the bus and the outputs
// (--bus, --log, --json/--report, --key, --quiet) taken into o, or false; the --set values into params,
// each checked against the kind (BadInput)
bool run_output_option(cli::Args &a, const std::string &opt, RunOptions &o);
void apply_sets(Params &params, const Kind &kind, const std::vector<std::pair<std::string, std::string>> &sets);

// tandem_hil plant's and tandem_hil rig's command lines (plant_run.cpp, run_cli.cpp)
int plant_command(int argc, char **argv);
int rig_command(int argc, char **argv);
// --realtime: the real-time scheduling class and locked memory where permitted, said where not; what was got
// (realtime.cpp)
std::string realtime_priority();

class Runner : public Host {
public:
    Runner(const RunOptions &o, Params &p, const Scenario &sc);
    // The run's exit status: 0 passed, 1 a figure out of tolerance, 3 the run
    // broke, 4 the controller refused the scenario's grasp or action up front.
    int run();
    // Lines saying which scenario quantities were derived, logged as events at the start.
    std::vector<std::string> derived;
    // Not empty: the scenario cannot be judged on this testbed (why); the run
    // goes as far as the grasp, so that the controller's own refusals come first.
    std::string scenario_refusal;
    // tandem_hil rig: the scenario's derivation, run once the controller's own values are in the parameters
    std::function<void()> rig_derive;

    void move(double distance, bool insert) override;
    void step(double distance) override;
    void param_write(const std::string &name, double value) override;
    void external_force(double newtons) override;
    void pad_friction(double mu) override;
    void event(const std::string &kind, const std::string &text) override;
    int mode() const override { return mode_; }
    int since_action() const override { return since_action_; }

    // The run's sequence before the action, the same for every kind (s): GRASP
    // is asked for kGraspAt into the run; the stand goes kStandAfterHold after
    // the heartbeat says HOLD; the kind acts from kActAfterHold after HOLD, once
    // the payload rests (within kRestBand over kRestWindow), at the latest
    // kActLatest after HOLD. A run with no HOLD by kHoldDeadline gave up; one
    // refused ends kAfterRefusal later.
    static constexpr double kGraspAt = 0.01, kStandAfterHold = 0.2, kActAfterHold = 0.5, kActLatest = 5.0;
    static constexpr double kRestWindow = 0.1, kRestBand = 10e-6, kHoldDeadline = 4.0, kAfterRefusal = 0.05;

private:
    // an event logged, and printed to out where there is one (an operator's prompt: stderr, even with --quiet)
    void event_to(std::FILE *out, const std::string &kind, const std::string &text);
    struct Pending {
        int opcode, index, cycle;
        double value;
        std::string refusal;  // the first reply said why it was refused; the second says when
        uint32_t fresh;       // the command's freshness, which its replies' MAC covers
    };
    bool host_phase(int cycle);
    bool at_rest(int cycle) const;
    void bus_out(int cycle);
    ControllerOutput bus_in(int cycle);
    void physics(int cycle);
    void record(int cycle, const ControllerOutput &out);
    // whether f was the controller's drive command for this cycle
    bool on_controller_frame(int cycle, const hal_can_frame_t &f);
    void on_reply(int cycle, const hal_can_frame_t &f, uint32_t fresh);
    void on_heartbeat(int cycle, const hal_can_frame_t &f);
    // the HOST_REPLY or HB_CTRL among those waiting that MAC frame mac authenticates (taken out of the
    // window; its freshness in *fresh), or false
    bool authentic(const hal_can_frame_t &mac, std::deque<hal_can_frame_t> &waiting, const char *what,
                   hal_can_frame_t *frame, uint32_t *fresh);
    void foreign(const std::string &what);
    void host_cmd(int opcode, int index, double value);
    int report(double wall_s, int fw_status);
    // the checks every run's report makes of what the bus showed: refusals, failed commands, an interruption,
    // commands another node sent or obeyed
    void bus_checks(Report &rep) const;
    // the report as JSON where --json says (stdout for -); false where it could not be written (said)
    bool write_report(const nlohmann::json &j, const std::string &log_lost) const;
    // the payload's position a rest is judged on: the plant's truth, or on a rig the payload sensor's
    double rest_position(const Sample &s) const { return o_.rig ? s.sensed_xm : s.truth.x_m; }
    // tandem_hil rig (rig.cpp): each cycle from the bus's SYNC to the next; the verdict from the bus alone
    int rig_loop();
    bool rig_cycle(int cycle, const std::vector<hal_can_frame_t> &frames);
    void rig_send();
    double rig_judge(Report &rep) const;
    int rig_report(double wall_s);
    void capture(const hal_can_frame_t &f);
    std::FILE *capture_ = nullptr;
    int sync_offset_ = 0;  // the bus's SYNC counter at cycle 0 (a rig's run: the bus's cycles are not ours)
    int sensors_missing_ = 0, sensors_silent_from_ = -1, syncs_lost_ = 0, commands_missing_ = 0;
    std::string bus_broke_;  // a rig's run: why the bus ended it (empty: it did not)
    // --controller external: the link to the bus and the controller's pre-flight (external.hpp); false where
    // it refused the run (said, and the report written)
    bool start_external();
    int refused_external(const std::string &why);
    // tandem_hil plant (plant_run.cpp): the cycle's pacing and the stand; the drives' command; the summary
    bool plant_phase(int cycle);
    void plant_frames(int cycle, const ControllerOutput &out);
    int plant_report(double wall_s);
    int commands_ = 0, gripped_ = 0, stand_off_cycle_ = -1;
    double held_z_ = 0;  // tandem_hil plant: the payload's height when the stand was taken away
    bool pushing_ = false;
    CycleTiming timing_;
    // where the run's text goes: stdout, or stderr where the report does (--json -)
    std::FILE *text_out() const { return o_.report == "-" ? stderr : stdout; }

    const RunOptions &o_;
    Params &p_;
    const Scenario &sc_;
    RunLog log_;
    Plant plant_;
    PlantNodes nodes_;
    Faults faults_;
    ForeignFrames foreign_;
    std::unique_ptr<Link> link_;
    Record rec_;
    std::vector<hal_can_frame_t> outbox_;
    std::map<int, Pending> pending_;  // host commands by sequence number
    std::vector<std::string> command_errors_;
    std::vector<std::string> obeyed_;  // the commands the controller took that the HIL never sent
    int seq_ = 0, cycle_ = 0;
    int64_t utime_ = 0;
    int end_cycle_ = -1, missed_ = 0, timeout_cycle_ = -1, stale_ = 0, refused_cycle_ = -1;
    // lock-step after a missed deadline: the missed cycles, then the first cycle answered in step again,
    // and late commands discarded after it (a skew would show here)
    int first_missed_ = -1, last_missed_ = -1, in_step_from_ = -1, stale_after_ = 0;
    int interrupted_ = 0;  // the signal that ended the run early, or 0
    std::string numeric_;   // the controller's numeric build (an external one says its own)
    std::string external_build_;  // an external controller's identity (22 F181), empty for one started here
    int missed_in_row_ = 0, silent_from_ = -1;  // an external controller that stopped answering: from when
    bool missed_fails() const { return missed_ > 0 && (!o_.realtime || timeout_cycle_ >= 0); }
    int mode_ = -1, fault_ = 0;       // as the controller's heartbeat says
    // the authenticated host traffic (auth.hpp): the key, the session, the HIL's freshness, the frames
    // waiting for their MAC, the last heartbeat counter taken
    BusKey key_;
    std::unique_ptr<FrameAuth> auth_;
    uint32_t fresh_ = 0, hb_fresh_ = 0;
    // the latest few frames waiting for their MAC (a forged one between a frame and its MAC costs nothing)
    static constexpr size_t kMacWindow = 4;
    // lock-step with an external controller: this many cycles in a row without its command (each waited
    // --cycle-timeout-ms for) and it is taken for gone
    static constexpr int kSilentCycles = 3;
    std::deque<hal_can_frame_t> reply_wait_, hb_wait_;
    int since_action_ = 0;
    std::unique_ptr<Action> action_;  // the kind's run from its action on
    bool stand_removed_ = false, killed_ = false, gave_up_ = false, grasp_sent_ = false;
    std::chrono::steady_clock::time_point wall0_;
};

}  // namespace tandem
