#include "response.hpp"

#include <algorithm>
#include <cmath>

namespace tandem::theory {

namespace {

struct Deriv {
    const ErrorSystem &s;
    Eigen::MatrixXd Minv;
    std::vector<Eigen::MatrixXd> AKA;  // A K_i A^T at the present sample

    ErrorState operator()(const ErrorState &x) const
    {
        ErrorState d = x;
        Eigen::VectorXd coupling = Eigen::VectorXd::Zero(x.e.size());
        for (size_t i = 0; i < x.ei.size(); ++i) {
            d.ei[i] = x.dei[i];
            d.dei[i] = -s.kvd[i] * x.dei[i] - s.kpd[i] * x.ei[i]; /* eq. 3-40, arms */
            coupling += AKA[i] * x.ei[i];
        }
        d.e = x.de;
        d.de = -s.kvmd * x.de - s.kpmd * x.e + Minv * coupling; /* eq. 3-39 with 3-40 */
        return d;
    }
};

ErrorState axpy(const ErrorState &x, const ErrorState &d, double h)
{
    ErrorState y = x;
    y.e += h * d.e;
    y.de += h * d.de;
    for (size_t i = 0; i < x.ei.size(); ++i) {
        y.ei[i] += h * d.ei[i];
        y.dei[i] += h * d.dei[i];
    }
    return y;
}

// one sample of RK4 with `substeps` steps, the arms' terms AKA as at that sample
ErrorState rk4_sample(const Deriv &f, ErrorState x, double h, int substeps)
{
    for (int j = 0; j < substeps; ++j) {
        const ErrorState k1 = f(x);
        const ErrorState k2 = f(axpy(x, k1, h / 2));
        const ErrorState k3 = f(axpy(x, k2, h / 2));
        const ErrorState k4 = f(axpy(x, k3, h));
        x = axpy(x, k1, h / 6);
        x = axpy(x, k2, h / 3);
        x = axpy(x, k3, h / 3);
        x = axpy(x, k4, h / 6);
    }
    return x;
}

// the state as one vector (e, de, then each arm's ei, dei) and back
Eigen::VectorXd flatten(const ErrorState &x)
{
    Eigen::Index n = x.e.size() + x.de.size();
    for (size_t i = 0; i < x.ei.size(); ++i) {
        n += x.ei[i].size() + x.dei[i].size();
    }
    Eigen::VectorXd v(n);
    Eigen::Index at = 0;
    auto put = [&](const Eigen::VectorXd &p) {
        v.segment(at, p.size()) = p;
        at += p.size();
    };
    put(x.e);
    put(x.de);
    for (size_t i = 0; i < x.ei.size(); ++i) {
        put(x.ei[i]);
        put(x.dei[i]);
    }
    return v;
}

void unflatten(const Eigen::VectorXd &v, ErrorState &x)
{
    Eigen::Index at = 0;
    auto get = [&](Eigen::VectorXd &p) {
        p = v.segment(at, p.size());
        at += p.size();
    };
    get(x.e);
    get(x.de);
    for (size_t i = 0; i < x.ei.size(); ++i) {
        get(x.ei[i]);
        get(x.dei[i]);
    }
}

}  // namespace

std::vector<ErrorState> simulate(const ErrorSystem &s, ErrorState x, double dt, int n,
                                 const std::function<Eigen::MatrixXd(int)> &rotation, int substeps)
{
    std::vector<ErrorState> out;
    out.reserve(std::max(n, 0));
    Deriv f{s, s.M.inverse(), {}};
    const double h = dt / substeps;
    if (!rotation) {
        // time-invariant: one sample of the RK4 steps is a linear map, taken
        // once from the unit states and then applied per sample (the same
        // arithmetic, without an allocation per derivative)
        f.AKA = s.K;
        const Eigen::VectorXd x0 = flatten(x);
        Eigen::MatrixXd step(x0.size(), x0.size());
        for (Eigen::Index c = 0; c < x0.size(); ++c) {
            ErrorState u = x;
            unflatten(Eigen::VectorXd::Unit(x0.size(), c), u);
            step.col(c) = flatten(rk4_sample(f, u, h, substeps));
        }
        Eigen::VectorXd v = x0;
        for (int k = 0; k < n; ++k) {
            unflatten(v, x);
            out.push_back(x);
            v = step * v;
        }
        return out;
    }
    for (int k = 0; k < n; ++k) {
        out.push_back(x);
        f.AKA.clear();
        for (const auto &K : s.K) {
            const Eigen::MatrixXd A = rotation(k);
            f.AKA.push_back(A * K * A.transpose());
        }
        x = rk4_sample(f, x, h, substeps);
    }
    return out;
}

ErrorSystem linear_axis(double M, double kpmd, double kvmd, const std::vector<double> &kpd,
                        const std::vector<double> &kvd, const std::vector<double> &k)
{
    auto s11 = [](double v) { return Eigen::MatrixXd::Constant(1, 1, v); };
    ErrorSystem s;
    s.M = s11(M);
    s.kpmd = s11(kpmd);
    s.kvmd = s11(kvmd);
    for (size_t i = 0; i < k.size(); ++i) {
        s.kpd.push_back(s11(kpd[i]));
        s.kvd.push_back(s11(kvd[i]));
        s.K.push_back(s11(k[i]));
    }
    return s;
}

static double final_value(const std::vector<double> &r, int tail)
{
    const int m = std::max(1, std::min<int>(tail, (int)r.size()));
    double fin = 0;
    for (int i = (int)r.size() - m; i < (int)r.size(); ++i) {
        fin += r[i];
    }
    return fin / m;
}

double peak_deviation(const std::vector<double> &r, int tail)
{
    if (r.empty()) {
        return 0;
    }
    const double fin = final_value(r, tail);
    double peak = 0;
    for (double x : r) {
        peak = std::max(peak, std::fabs(x - fin));
    }
    return peak;
}

double settling_time_within(const std::vector<double> &r, double dt, double band_abs, int tail)
{
    if (r.empty()) {
        return 0;
    }
    const double fin = final_value(r, tail);
    for (int i = (int)r.size() - 1; i >= 0; --i) {
        if (std::fabs(r[i] - fin) > band_abs) {
            return (i + 1) * dt;
        }
    }
    return 0;
}

double settling_time(const std::vector<double> &r, double dt, double band, int tail)
{
    return settling_time_within(r, dt, band * peak_deviation(r, tail), tail);
}

std::vector<double> smooth(const std::vector<double> &v, int width)
{
    const int h = width / 2, n = (int)v.size();
    std::vector<double> out(n);
    for (int i = 0; i < n; ++i) {
        const int a = std::max(0, i - h), b = std::min(n - 1, i + h);
        double s = 0;
        for (int k = a; k <= b; ++k) {
            s += v[k];
        }
        out[i] = s / (b - a + 1);
    }
    return out;
}

std::vector<double> component(const std::vector<ErrorState> &r, int which, int k)
{
    std::vector<double> out;
    out.reserve(r.size());
    for (const auto &x : r) {
        out.push_back(which < 0 ? x.e(k) : x.ei[which](k));
    }
    return out;
}

}  // namespace tandem::theory
