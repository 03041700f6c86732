// series.hpp - the recorded frames as one sample per control cycle (each
// cycle opens with SYNC), decoded with the DBC's generated C: the drives'
// encoder counts (unwrapped), the currents the controller commanded, the tip
// deflections and the payload position from the sensor node, the
// controller's mode from its heartbeat. Then the signals the fit's equations
// use, through one zero-phase low-pass so that every term sees the same
// filter.
#pragma once

#include <array>
#include <vector>

#include "frames.hpp"

namespace tandem::calib {

struct Cycle {
    bool fb[2] = {false, false}, sensors = false, cmd = false;
    double counts[2] = {0, 0};    // encoder, unwrapped
    bool enabled[2] = {false, false}, limited[2] = {false, false};
    double i_cmd[2] = {0, 0};     // A, the command answering this cycle (the drives apply it from the next boundary)
    bool cmd_on[2] = {false, false};
    double defl[2] = {0, 0}, xm = 0;  // m
    bool present = false, defl_ok = false;
    int mode = -1;                // the controller's state, as its last heartbeat said
    bool commanded = false;       // a host command (other than MODE) came since the grasp's HOLD
    int counter = -1;             // the SYNC counter of this cycle (0-255)
    bool sync_lost = false;       // the recording lost this cycle's SYNC: the cycle is rebuilt from its frames
                                  // (each names its cycle in its alive counter), or, all of them lost, left empty
};

// What the recording lost of the bus's cycles: SYNC frames (their cycles rebuilt from the frames that name
// them), whole cycles (left empty: the fit uses nothing that leans on them), frames that named no cycle near.
struct Continuity {
    long syncs_lost = 0, cycles_lost = 0, gaps = 0, out_of_place = 0;
};

// One cycle per SYNC, in order, by the SYNC counter: a SYNC the recording lost
// (a capture that dropped frames) is found by the counter's step and its cycle
// rebuilt from the frames that carry its counter in their alive field; a
// cycle lost whole is left empty (Continuity says how many). Throws InputError
// when a frame type the fit needs never appears (naming it). Until the host commands something after
// the grasp has reached HOLD (a squeeze change, a step, a move), the payload
// may still rest on the support it was grasped from, whose friction the
// model does not have: those cycles are marked not `commanded`.
std::vector<Cycle> cycles_of(const Recording &r, Continuity *cont = nullptr);

struct Signals {
    double period = 1e-3;
    std::vector<double> a[2], v[2], d[2], dd[2], u[2], s[2], am;  // per sample
    std::vector<char> axis_ok[2], payload_ok;                    // where each equation holds and is used
    std::vector<double> x_raw[2], d_raw[2];  // as measured (unfiltered): the encoders' positions, the deflections
    std::vector<double> f_raw[2];            // the motor force over [t_k, t_k+1] (cycle k-1's command)
    std::vector<double> y, vy;               // the payload through the arms (x_i - d_i), low-passed, and its rate
    std::vector<double> t;
};

struct SignalOptions {
    double m_per_count = 0, force_per_amp = 0, contact_defl = 2e-4;
    double cutoff_hz = 25;   // the low-pass every term goes through
    double v_min = 2e-3;     // m/s: an axis moves (Coulomb friction acts as f_c sign(v))
};

// The terms of the equations of motion at every sample (see fit.hpp).
Signals signals_of(const std::vector<Cycle> &c, const SignalOptions &o);

// Zero-phase second-order Butterworth low-pass (forward and back).
std::vector<double> lowpass(const std::vector<double> &x, double cutoff_hz, double period);

}  // namespace tandem::calib
