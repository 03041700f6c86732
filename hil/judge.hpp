// judge.hpp - figures computed from the outside: the plant's truth, the target
// the HIL commanded, and the parameters (the designed responses of the
// theory). Shared by the scenario kinds.
#pragma once

#include <array>
#include <vector>

#include "record.hpp"
#include "report.hpp"
#include "scenario.hpp"
#include "stats.hpp"

namespace tandem {

// The windows the judges read (s): a transport's tracking is judged up to
// kTrackingAfterMove after the move, its residual vibration from
// kSettledAfterMove on; a steady state (a displacement, a contact force) is
// the mean of the run's last kSteadyWindow.
constexpr double kTrackingAfterMove = 0.5;
constexpr double kSettledAfterMove = 0.1;
constexpr double kSteadyWindow = 0.5;
// On a rig (Kind::judge_on_rig) the sensors' readings are judged as means of kSensorMean samples (their
// noise), a change against the level of the kBeforeChange before it.
constexpr int kSensorMean = 10;
constexpr double kBeforeChange = 0.1;

// arm 1's share of the net force: feedforward and feedback (3.4, eq. 3-12/3-13)
struct Shares {
    double ff, fb;
};
Shares allocation(const Params &p);

// The testbed as it really is (plant.*), which the theory's figures are
// worked out for: a controller on a model off the truth (model.* set, or a
// calibration loaded) then shows as a miss. The payload mass the law means
// (payload and both pads), each spring's stiffness and viscous coefficient.
double true_M(const Params &p);
double true_k(const Params &p, int i);
double true_c(const Params &p, int i);

// The internal (squeeze) force the springs hold at sample s:
// F_in = (1 - a) F_1 - a F_2, with a arm 1's share.
double internal_force(const Params &p, const Sample &s);

// The payload error e = x_md - x_m at sample k (commanded target, truth).
double payload_error(const Record &r, int k);

// The arm errors e_i = x_id - x_i at sample k, with the hand targets the law
// sets from the payload's true state and the true springs (eq. 3-27 with the viscous term of 3-28,
// erratum sign): x_id = x_m + (F_id - c_i (v_i - v_m)) / k_i, F_id the
// allocated share of the net force of eq. 3-30 on the true payload error plus
// the internal force.
std::array<double, 2> arm_errors(const Record &r, int k);


// The payload (and arm) errors over n samples from the action on settle as the
// designed error system (eq. 3-39/3-40) does from the same initial errors.
// Tolerances: settle_rel, settle_filter_samples, noise_band_factor,
// residual_rel (what the payload may keep at rest, against its initial error).
// Judged where the target stands still (at_rest); under a move, reported.
void judge_settling(const Record &r, const Checks &c, Report &rep, int n, bool at_rest);

// How long the designed error system (eq. 3-39/3-40) takes to bring a payload
// error e0 (at rest) under `below` for good (s; 10 s at most).
double designed_decay_time(const Params &p, double e0, double below);

// Where tracking is judged to: kTrackingAfterMove after the move (which starts
// the cycle after the action's)
int tracking_end(const Record &r);

// The payload tracks the commanded target from sample `from` to half a second
// after the move (max_tracking_error_m), the squeeze stays within
// internal_force_rel of ctl.f_in from the action on.
void judge_tracking(const Record &r, const Checks &c, Report &rep, int from, const char *note);

}  // namespace tandem
