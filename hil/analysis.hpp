// analysis.hpp - figures from recorded signals, and the designed error system
// they are held against (thesis eq. 3-39/3-40 in one dimension).
#pragma once

#include <array>
#include <vector>

namespace tandem {

// Last time (from the start of r, at period dt) that |r - r_final| exceeds
// band * max|r - r_final|; r_final is the mean of the last `tail` samples.
double settling_time(const std::vector<double> &r, double dt, double band = 0.02, int tail = 50);

struct DesignedSystem {
    double kpmd, kvmd;
    std::array<double, 2> kpd, kvd, k;  // arm poles and spring stiffnesses
    double M;
};

struct ErrorState {
    double e, de;                  // payload error x_md - x_m and rate
    std::array<double, 2> ei, dei; // arm errors x_id - x_i and rates
};

// The designed 1-D error system from an initial state, sampled every dt for n
// samples (RK4 at dt/20):
//   e_i'' = -K_vid e_i' - K_pid e_i                          (arms, eq. 3-37 designed)
//   e''   = -K_vmd e' - K_pmd e + sum_i k_i e_i / M          (payload, eq. 3-38 designed)
std::vector<ErrorState> simulate_designed(const DesignedSystem &s, ErrorState x0, double dt, int n);

// Centred moving average over `width` samples (odd), shorter at the ends:
// settling times of noisy measured errors are read off this, and the designed
// response they are held against goes through the same filter.
std::vector<double> smooth(const std::vector<double> &v, int width);

double max_abs(const std::vector<double> &v);
double rms(const std::vector<double> &v);
double mean_tail(const std::vector<double> &v, int n);

}  // namespace tandem
