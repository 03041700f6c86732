// stats.hpp - the few statistics of a sequence the HIL's judges and the
// calibration share: one definition each.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

namespace tandem {

// the largest |x| (0 for none)
inline double max_abs(const std::vector<double> &v)
{
    double m = 0;
    for (double x : v) {
        m = std::max(m, std::fabs(x));
    }
    return m;
}

// the root mean square (0 for none)
inline double rms(const std::vector<double> &v)
{
    double s = 0;
    for (double x : v) {
        s += x * x;
    }
    return v.empty() ? 0 : std::sqrt(s / (double)v.size());
}

// the integrated autocorrelation time of a sequence (samples): 1 + 2 sum of its
// autocorrelations, up to the first below 0.02 (1 for fewer than 100 values)
inline double corr_time(const std::vector<double> &r)
{
    const size_t n = r.size();
    if (n < 100) {
        return 1;
    }
    double var = 0;
    for (double x : r) {
        var += x * x;
    }
    double tau = 1;
    for (size_t lag = 1; lag < std::min<size_t>(n / 4, 2000); ++lag) {
        double c = 0;
        for (size_t k = lag; k < n; ++k) {
            c += r[k] * r[k - lag];
        }
        const double rho = c / var;
        if (rho < 0.02) {
            break;
        }
        tau += 2 * rho;
    }
    return tau;
}

// the mean of the last n values (of all where there are fewer; 0 for none)
inline double mean_tail(const std::vector<double> &v, int n)
{
    if (v.empty()) {
        return 0;
    }
    const int m = std::min<int>(n, (int)v.size());
    double s = 0;
    for (int i = (int)v.size() - m; i < (int)v.size(); ++i) {
        s += v[i];
    }
    return s / m;
}

}  // namespace tandem

namespace tandem {

// the p-th percentile (0-100) by nearest rank: the smallest value with at least p % of the values at or below
// it (0 for none); the sequence is copied
inline double percentile(std::vector<double> v, double p)
{
    if (v.empty()) {
        return 0;
    }
    const size_t rank = (size_t)std::ceil(p / 100.0 * (double)v.size());
    const size_t k = rank == 0 ? 0 : std::min(v.size(), rank) - 1;
    std::nth_element(v.begin(), v.begin() + (long)k, v.end());
    return v[k];
}

}  // namespace tandem
