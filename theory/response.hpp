// response.hpp - the designed error system of the elastic cooperative law and
// the figures read off a response: one definition for the HIL's testbed
// scenarios (1-D) and the planar simulation (x, y, phi).
#pragma once

#include <Eigen/Dense>

#include <functional>
#include <vector>

namespace tandem::theory {

// The error system of thesis eq. 3-39 with the designed blocks of eq. 3-40,
// for an object in a D-dimensional task space held by n arms:
//   e_i'' = -K_vid e_i' - K_pid e_i                              (each arm)
//   e''   = -K_vmd e' - K_pmd e + M^-1 sum_i A K_i A^T e_i       (the object)
// with e = x_md - x_m, e_i = x_id - x_i, K_i the tip stiffness in the object
// frame and A the object frame's rotation (identity on a linear axis).
struct ErrorSystem {
    Eigen::MatrixXd M, kpmd, kvmd;
    std::vector<Eigen::MatrixXd> kpd, kvd, K;  // per arm
};

struct ErrorState {
    Eigen::VectorXd e, de;                 // object error and rate
    std::vector<Eigen::VectorXd> ei, dei;  // arm errors and rates
};

// The designed response from x0, sampled every dt for n samples (x0 first),
// by RK4 with `substeps` steps per sample. rotation(k), when given, is A at
// sample k (the planar object's frame turns as it moves).
std::vector<ErrorState> simulate(const ErrorSystem &s, ErrorState x0, double dt, int n,
                                 const std::function<Eigen::MatrixXd(int)> &rotation = {}, int substeps = 20);

// The scalar error system of one linear axis: payload mass M, designed
// payload poles (kpmd, kvmd), per arm designed poles and tip stiffness.
ErrorSystem linear_axis(double M, double kpmd, double kvmd, const std::vector<double> &kpd,
                        const std::vector<double> &kvd, const std::vector<double> &k);

// Settling time of a response r sampled every dt: the time after which
// |r - r_final| stays within band * max |r - r_final|, r_final the mean of
// the last `tail` samples.
double settling_time(const std::vector<double> &r, double dt, double band = 0.02, int tail = 1);

// The same with an absolute band: |r - r_final| <= band_abs from then on
// (a band no narrower than what noise allows, say).
double settling_time_within(const std::vector<double> &r, double dt, double band_abs, int tail = 1);

// max |r - r_final|, r_final the mean of the last `tail` samples
double peak_deviation(const std::vector<double> &r, int tail = 1);

// Centred moving average over `width` samples (odd), shorter at the ends:
// settling times of noisy measured errors are read off this, and the designed
// response they are held against goes through the same filter.
std::vector<double> smooth(const std::vector<double> &v, int width);

// Component k of each sample's object error (which = -1) or arm i's error.
std::vector<double> component(const std::vector<ErrorState> &r, int which, int k);

}  // namespace tandem::theory
