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
