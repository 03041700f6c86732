#include "analysis.hpp"

#include <algorithm>
#include <cmath>

namespace tandem {

double mean_tail(const std::vector<double> &v, int n)
{
    if (v.empty()) {
        return 0;
    }
    int m = std::min<int>(n, (int)v.size());
    double s = 0;
    for (int i = (int)v.size() - m; i < (int)v.size(); ++i) {
        s += v[i];
    }
    return s / m;
}

double settling_time(const std::vector<double> &r, double dt, double band, int tail)
{
    if (r.empty()) {
        return 0;
    }
    const double fin = mean_tail(r, tail);
    double peak = 0;
    for (double x : r) {
        peak = std::max(peak, std::fabs(x - fin));
    }
    const double lim = band * peak;
    for (int i = (int)r.size() - 1; i >= 0; --i) {
        if (std::fabs(r[i] - fin) > lim) {
            return (i + 1) * dt;
        }
    }
    return 0;
}

static ErrorState deriv(const DesignedSystem &s, const ErrorState &x)
{
    ErrorState d{};
    double coupling = 0;
    for (int i = 0; i < 2; ++i) {
        d.ei[i] = x.dei[i];
        d.dei[i] = -s.kvd[i] * x.dei[i] - s.kpd[i] * x.ei[i];
        coupling += s.k[i] * x.ei[i];
    }
    d.e = x.de;
    d.de = -s.kvmd * x.de - s.kpmd * x.e + coupling / s.M;
    return d;
}

static ErrorState axpy(const ErrorState &x, const ErrorState &d, double h)
{
    ErrorState y = x;
    y.e += h * d.e;
    y.de += h * d.de;
    for (int i = 0; i < 2; ++i) {
        y.ei[i] += h * d.ei[i];
        y.dei[i] += h * d.dei[i];
    }
    return y;
}

std::vector<ErrorState> simulate_designed(const DesignedSystem &s, ErrorState x, double dt, int n)
{
    std::vector<ErrorState> out;
    out.reserve(n);
    const int sub = 20;
    const double h = dt / sub;
    for (int k = 0; k < n; ++k) {
        out.push_back(x);
        for (int j = 0; j < sub; ++j) {
            ErrorState k1 = deriv(s, x);
            ErrorState k2 = deriv(s, axpy(x, k1, h / 2));
            ErrorState k3 = deriv(s, axpy(x, k2, h / 2));
            ErrorState k4 = deriv(s, axpy(x, k3, h));
            x.e += h / 6 * (k1.e + 2 * k2.e + 2 * k3.e + k4.e);
            x.de += h / 6 * (k1.de + 2 * k2.de + 2 * k3.de + k4.de);
            for (int i = 0; i < 2; ++i) {
                x.ei[i] += h / 6 * (k1.ei[i] + 2 * k2.ei[i] + 2 * k3.ei[i] + k4.ei[i]);
                x.dei[i] += h / 6 * (k1.dei[i] + 2 * k2.dei[i] + 2 * k3.dei[i] + k4.dei[i]);
            }
        }
    }
    return out;
}

std::vector<double> smooth(const std::vector<double> &v, int width)
{
    const int h = width / 2, n = (int)v.size();
    std::vector<double> out(n);
    for (int i = 0; i < n; ++i) {
        int a = std::max(0, i - h), b = std::min(n - 1, i + h);
        double s = 0;
        for (int k = a; k <= b; ++k) {
            s += v[k];
        }
        out[i] = s / (b - a + 1);
    }
    return out;
}

double max_abs(const std::vector<double> &v)
{
    double m = 0;
    for (double x : v) {
        m = std::max(m, std::fabs(x));
    }
    return m;
}

double rms(const std::vector<double> &v)
{
    if (v.empty()) {
        return 0;
    }
    double s = 0;
    for (double x : v) {
        s += x * x;
    }
    return std::sqrt(s / v.size());
}

}  // namespace tandem
