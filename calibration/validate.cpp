#include "validate.hpp"

#include <cmath>

#include "oe.hpp"

namespace tandem::calib {
namespace {

// the correlation of a with b shifted by lag (b[k - lag]: a positive lag
// pairs a with b's past), over pairs inside one window of L samples (the
// windows are not contiguous in the recording)
double corr(const std::vector<double> &a, const std::vector<double> &b, int lag, size_t L)
{
    double ab = 0, aa = 0, bb = 0, ma = 0, mb = 0;
    const size_t n = a.size();
    for (size_t k = 0; k < n; ++k) {
        ma += a[k];
        mb += b[k];
    }
    ma /= (double)n;
    mb /= (double)n;
    for (size_t k = 0; k < n; ++k) {
        aa += (a[k] - ma) * (a[k] - ma);
        bb += (b[k] - mb) * (b[k] - mb);
        const long j = (long)(k % L) - lag;  // the partner's place in k's window
        if (j >= 0 && j < (long)L) {
            ab += (a[k] - ma) * (b[k - k % L + (size_t)j] - mb);
        }
    }
    return aa > 0 && bb > 0 ? ab / std::sqrt(aa * bb) : 0.0;
}

}  // namespace

Validation validate(const Signals &s, const double value[N_PARAMS], const FitOptions &o)
{
    Validation v;
    const char *names[4] = {"encoder 1", "encoder 2", "deflection 1", "deflection 2"};
    for (int c = 0; c < kOeOutputs; ++c) {
        v.out[c].name = names[c];
    }
    SystemOe oe = system_windows(s, o.oe_window, o.current_bw_hz);
    if (oe.start.empty() || !(value[W1] > 0 && value[W2] > 0 && value[M] > 0)) {
        return v;  // nothing to check on, or no model to integrate (a mass not positive)
    }
    double sc[N_PARAMS], q[N_PARAMS];
    for (int p = 0; p < N_PARAMS; ++p) {
        sc[p] = std::max(std::fabs(value[p]), param_floor(p));
        q[p] = value[p] / sc[p];
    }
    ceres::Problem problem;
    add_system_oe(problem, oe, s, q, sc);
    problem.SetParameterBlockConstant(q);  // the model as it is; only the windows' starts (and o_2) fitted
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_SCHUR;
    so.num_threads = o.threads;
    so.logging_type = ceres::SILENT;
    so.max_num_iterations = 200;
    ceres::Solver::Summary sum;
    ceres::Solve(so, &problem, &sum);
    if (!sum.IsSolutionUsable()) {
        return v;
    }
    std::vector<double> r[kOeOutputs];
    system_oe_residuals(problem, oe, r);
    const size_t L = (size_t)oe.length;
    v.windows = (long)oe.start.size();
    v.samples = (long)(oe.start.size() * L);
    for (int c = 0; c < kOeOutputs; ++c) {
        const int axis = c % 2;
        std::vector<double> u;  // the output's axis's motor force, window after window
        double err = 0, sig = 0;
        for (size_t w = 0; w < oe.start.size(); ++w) {
            const size_t k0 = oe.start[w];
            const std::vector<double> &y = c < 2 ? s.x_raw[axis] : s.d_raw[axis];
            double mean = 0;
            for (size_t j = 0; j < L; ++j) {
                mean += y[k0 + j] / (double)L;
            }
            for (size_t j = 0; j < L; ++j) {
                sig += (y[k0 + j] - mean) * (y[k0 + j] - mean);
                err += r[c][w * L + j] * r[c][w * L + j];
                u.push_back(s.f_raw[axis][k0 + j]);
            }
        }
        OutputCheck &out = v.out[c];
        out.fit_percent = sig > 0 ? 100 * (1 - std::sqrt(err / sig)) : 0.0;
        out.band = 2.58 / std::sqrt((double)r[c].size());
        for (int lag = 1; lag <= kLags; ++lag) {
            out.autocorr.push_back(corr(r[c], r[c], lag, L));
            out.auto_outside += std::fabs(out.autocorr.back()) > out.band;
        }
        for (int lag = -kLags; lag <= kLags; ++lag) {
            out.xcorr.push_back(corr(r[c], u, lag, L));
            out.x_outside += std::fabs(out.xcorr.back()) > out.band;
        }
    }
    return v;
}

}  // namespace tandem::calib
