// oe.hpp - the model in output-error form: both axes and the payload
// (fit.hpp's equations) integrated over windows of the recording from the
// measured motor forces, the residuals on what the sensors measured: each
// encoder's position and each deflection. The motor force (the commanded
// current by the force per ampere, as the drives apply it: cycle k-1's
// command over [t_k, t_k+1]) is the only input, and it carries no noise;
// the noise model is white Gaussian noise on each output (the encoders'
// quantisation, the deflection sensors' noise and resolution), each
// weighted by its residual rms. Each window starts from a state of its own
// (multiple shooting, the windows not tied to each other), so that the
// arms, free masses once the servo's answer is replaced by its recorded
// currents, do not drift away over the recording.
//
// Why not the payload alone, driven by the arms' encoders: its damper then
// sees the encoders' 2.4 um steps as velocity spikes, an input noise the
// fit answers by moving damping from one spring to the other (measured on
// the plant's own noise-free motion with only the quantisation added: c_1
// 50 % low and c_2 40 % high).
//
// Coulomb friction as the testbed's rail has it, a force that wants zero
// velocity, capped at f_c (it holds a carriage still while the other forces
// stay below f_c); semi-implicit Euler in 32 substeps a sample, the dampers
// on the substep's starting velocities. At 8 substeps the integration's own
// error (on a recording of continuous motion: tests/unit/test_oe.cpp) put the
// rails' viscous terms 1.6 % low at 5 sigma and the deflections' residuals
// 20 % above the sensors' noise; at 32 both are within the noise.
#pragma once

#include <array>
#include <functional>
#include <vector>

#include <Eigen/Dense>
#include <ceres/ceres.h>

#include "fit.hpp"
#include "series.hpp"

namespace tandem::calib {

constexpr int kOeOutputs = 4;  // x_1, x_2, d_1, d_2

struct SystemOe {
    int length = 0;                         // samples a window spans
    std::vector<size_t> start;              // each window's first sample
    std::vector<std::array<double, 6>> dz;  // per window: its start's offset from the measured one (um, mm/s)
    double do2 = 0;                         // o_2's offset from its first estimate (um)
    double o2 = 0;                          // (x_2 - d_2) - (x_1 - d_1): how far arm 2's zero lies from arm 1's (m)
    double sigma[kOeOutputs] = {1e-6, 1e-6, 3e-6, 3e-6};  // each output's residual rms (m): the weights
    std::vector<char> live;                 // per window: still in the problem
    std::vector<ceres::ResidualBlockId> blocks;  // the live windows'
    std::vector<double> fsub[2];            // each motor's force over each substep (N)
};

// The windows (whole windows of `length` samples inside each run of samples
// where both axes and the payload's equations hold), and the motor forces:
// the drives' current loops taken as first order at current_bw_hz.
SystemOe system_windows(const Signals &s, int length, double current_bw_hz);

// Adds each window's residual block: the parameters q[N_PARAMS] (one block,
// each over its scale sc[]), the window's start and o_2's offset.
void add_system_oe(ceres::Problem &problem, SystemOe &oe, const Signals &s, double *q, const double *sc);

// Drops the windows the model does not follow (their whitened rms over three
// times the median window's: a friction regime the start got wrong, what the
// model lacks); returns how many.
long drop_outlying_windows(ceres::Problem &problem, SystemOe &oe);

// The median window's whitened rms: about 0.7 where the model follows the
// recording to its sensors' noise.
double median_window_score(ceres::Problem &problem, SystemOe &oe);

// Each output's residuals (m), live window after window, at the present values.
void system_oe_residuals(ceres::Problem &problem, const SystemOe &oe, std::vector<double> out[kOeOutputs]);

// A problem's parameter blocks for normal_matrix: the fitted ones with the
// parameter each of their entries is (-1: a nuisance, eliminated), and the
// local ones (each touched by one residual block: eliminated first).
struct BlockMap {
    std::vector<double *> global;
    std::vector<std::vector<int>> param;  // per global block, per entry
    std::vector<double *> local;
    int local_size = 0;
};

// The normal matrix of the fitted parameters (N_PARAMS square, zero where a
// parameter is not in the problem) with every nuisance eliminated (its Schur
// complement), from the problem's Jacobian at the present values; each
// residual's row weighted by 1/tau(its block, its row in the block):
// residuals correlated over tau samples carry that much less.
Eigen::MatrixXd normal_matrix(ceres::Problem &problem, const BlockMap &map,
                              const std::function<double(ceres::ResidualBlockId, int row)> &tau);

// The model in output-error form, from the equation-error values q0 (each
// parameter over res.scale): where the recording has windows, q0, res's
// values, unbounded minimum and output-error figures, and JtJ, become its.
void output_error(FitResult &res, const Signals &s, const FitOptions &o, double q0[N_PARAMS], Eigen::MatrixXd &JtJ);

}  // namespace tandem::calib
