#include "fit.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <thread>

#include <Eigen/Dense>
#include <ceres/ceres.h>

namespace tandem::calib {
namespace {

const char *kKeys[N_PARAMS] = {"model.W1", "model.k1", "model.c1", "model.viscous1", "model.coulomb1", "model.W2",
                               "model.k2", "model.c2", "model.viscous2", "model.coulomb2", "model.M"};
const char *kUnits[N_PARAMS] = {"kg", "N/m", "N*s/m", "N*s/m", "N", "kg", "N/m", "N*s/m", "N*s/m", "N", "kg"};
// the smallest scale a parameter is fitted on (a nominal of 0 still gets one)
const double kFloor[N_PARAMS] = {0.1, 10, 0.1, 0.1, 0.1, 0.1, 10, 0.1, 0.1, 0.1, 0.01};

// The residuals are linear in the parameters: each is a row of constant
// coefficients (its terms by the parameters' scales, whitened) less a
// target, so the Jacobian is that row, given analytically. Rows go in chunks
// (a few hundred residuals per Ceres block, not one block per sample: the
// per-block overhead dominated the solve). The Huber loss is applied per
// residual inside the chunk, as sqrt(rho(r^2)) with its sign: the same
// objective, sum rho(r^2), that a HuberLoss on one-residual blocks minimises.
constexpr double kHuber = 1.345;  // in units of the channel's sigma
constexpr int kChunk = 2048;

class Rows : public ceres::CostFunction {
public:
    Rows(std::vector<int> sizes, const bool *robust) : robust_(robust)
    {
        for (int n : sizes) {
            mutable_parameter_block_sizes()->push_back(n);
            cols_ += n;
        }
    }
    void add(const double *c, double y)
    {
        c_.insert(c_.end(), c, c + cols_);
        y_.push_back(y);
        set_num_residuals((int)y_.size());
    }
    bool full() const { return y_.size() >= (size_t)kChunk; }
    bool Evaluate(double const *const *q, double *r, double **jac) const override
    {
        const auto &sizes = parameter_block_sizes();
        for (size_t k = 0; k < y_.size(); ++k) {
            const double *c = &c_[k * (size_t)cols_];
            double raw = -y_[k];
            for (size_t b = 0, off = 0; b < sizes.size(); off += (size_t)sizes[b], ++b) {
                for (int j = 0; j < sizes[b]; ++j) {
                    raw += c[off + (size_t)j] * q[b][j];
                }
            }
            double slope = 1;  // d r / d raw
            r[k] = raw;
            if (*robust_ && std::fabs(raw) > kHuber) {
                const double rt = std::sqrt(2 * kHuber * std::fabs(raw) - kHuber * kHuber);
                r[k] = std::copysign(rt, raw);
                slope = kHuber / rt;
            }
            for (size_t b = 0, off = 0; jac && b < sizes.size(); off += (size_t)sizes[b], ++b) {
                for (int j = 0; jac[b] && j < sizes[b]; ++j) {
                    jac[b][k * (size_t)sizes[b] + (size_t)j] = c[off + (size_t)j] * slope;
                }
            }
        }
        return true;
    }

private:
    const bool *robust_;
    int cols_ = 0;
    std::vector<double> c_, y_;
};

struct Problem {
    double sc[N_PARAMS];
    double q[2][5], qm[1];
    bool robust = false;  // the Huber loss on (off: the plain residuals, for the channels' rms)
    ceres::Problem problem;
    std::vector<ceres::ResidualBlockId> blocks[3];
    long rows[3] = {0, 0, 0};
};

// the residual blocks of one pass, weighted 1 / sigma per channel
void build(Problem &P, const Signals &s, const double sigma[3], bool robust)
{
    P.robust = robust;
    const size_t n = s.am.size();
    for (int ch = 0; ch < 3; ++ch) {
        const bool axis = ch < 2;
        std::vector<double *> params = axis ? std::vector<double *>{P.q[ch]} : std::vector<double *>{P.q[0], P.q[1], P.qm};
        Rows *chunk = nullptr;
        auto flush = [&] {
            if (chunk) {
                P.blocks[ch].push_back(P.problem.AddResidualBlock(chunk, nullptr, params));
                chunk = nullptr;
            }
        };
        const double w = 1 / sigma[ch];
        for (size_t k = 0; k < n; ++k) {
            if (!(axis ? s.axis_ok[ch][k] : s.payload_ok[k])) {
                continue;
            }
            if (!chunk) {
                chunk = new Rows(axis ? std::vector<int>{5} : std::vector<int>{5, 5, 1}, &P.robust);
            }
            if (axis) {
                const double *sc = P.sc + 5 * ch;
                const double c[5] = {s.a[ch][k] * sc[0] * w, s.d[ch][k] * sc[1] * w, s.dd[ch][k] * sc[2] * w,
                                     s.v[ch][k] * sc[3] * w, s.s[ch][k] * sc[4] * w};
                chunk->add(c, s.u[ch][k] * w);
            } else {
                const double *sc = P.sc;
                const double c[11] = {0, -s.d[0][k] * sc[K1] * w, -s.dd[0][k] * sc[C1] * w, 0, 0,
                                      0, -s.d[1][k] * sc[K2] * w, -s.dd[1][k] * sc[C2] * w, 0, 0,
                                      s.am[k] * sc[M] * w};
                chunk->add(c, 0);
            }
            ++P.rows[ch];
            if (chunk->full()) {
                flush();
            }
        }
        flush();
    }
    for (int i = 0; i < 2; ++i) {
        for (int j = 0; j < 5 && P.problem.HasParameterBlock(P.q[i]); ++j) {
            P.problem.SetParameterLowerBound(P.q[i], j, 0.0);
        }
    }
    if (P.problem.HasParameterBlock(P.qm)) {
        P.problem.SetParameterLowerBound(P.qm, 0, 0.0);
    }
}

// residuals of one channel (unwhitened, N) at the present parameters
std::vector<double> channel_residuals(Problem &P, int ch, double sigma)
{
    std::vector<double> out;
    ceres::Problem::EvaluateOptions eo;
    eo.residual_blocks = P.blocks[ch];
    const bool robust = P.robust;
    P.robust = false;
    double cost;
    P.problem.Evaluate(eo, &cost, &out, nullptr, nullptr);
    P.robust = robust;
    for (double &r : out) {
        r *= sigma;
    }
    return out;
}

double rms(const std::vector<double> &r)
{
    double s = 0;
    for (double x : r) {
        s += x * x;
    }
    return r.empty() ? 0 : std::sqrt(s / (double)r.size());
}

// integrated autocorrelation time of a residual sequence (samples)
double corr_time(const std::vector<double> &r)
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

}  // namespace

const char *param_key(int p) { return kKeys[p]; }
const char *param_unit(int p) { return kUnits[p]; }

FitResult fit(const Signals &s, const double nominal[N_PARAMS], const FitOptions &o)
{
    FitResult res{};
    double sigma[3] = {0.1, 0.1, 0.1};  // N: a first guess, measured after the first pass
    double q0[2][5], qm0 = 1;
    for (int i = 0; i < 2; ++i) {
        for (int j = 0; j < 5; ++j) {
            q0[i][j] = 1;
        }
    }
    double seconds = 0;
    for (int p = 0; p < N_PARAMS; ++p) {
        res.scale[p] = std::max(std::fabs(nominal[p]), kFloor[p]);
    }
    std::unique_ptr<Problem> P;
    for (int pass = 0; pass < 2; ++pass) {
        P = std::make_unique<Problem>();
        std::copy(res.scale, res.scale + N_PARAMS, P->sc);
        std::copy(&q0[0][0], &q0[0][0] + 10, &P->q[0][0]);
        P->qm[0] = qm0;
        build(*P, s, sigma, o.robust && pass == 1);
        for (int ch = 0; ch < 3; ++ch) {
            res.samples[ch] = P->rows[ch];
        }
        if (res.samples[0] + res.samples[1] + res.samples[2] == 0) {
            break;
        }
        ceres::Solver::Options so;
        so.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
        so.num_threads = (int)std::clamp(std::thread::hardware_concurrency(), 1u, 4u);  // chunks evaluated in parallel
        so.initial_trust_region_radius = 1e10;  // the residuals are linear: a Gauss-Newton step at once
        so.logging_type = ceres::SILENT;
        so.max_num_iterations = 100;
        so.function_tolerance = 1e-9;  // 1e-5 of a value at most, 0.002 sigma (measured)
        so.parameter_tolerance = 1e-9;
        so.gradient_tolerance = 1e-10;
        ceres::Solver::Summary sum;
        const auto t0 = std::chrono::steady_clock::now();
        ceres::Solve(so, &P->problem, &sum);
        seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        res.iterations += (int)sum.iterations.size();
        std::copy(&P->q[0][0], &P->q[0][0] + 10, &q0[0][0]);
        qm0 = P->qm[0];
        for (int ch = 0; ch < 3; ++ch) {
            const double r = rms(channel_residuals(*P, ch, sigma[ch]));
            sigma[ch] = r > 0 ? r : sigma[ch];
        }
    }
    res.solve_s = seconds;
    for (int p = 0; p < N_PARAMS; ++p) {
        res.nominal[p] = nominal[p];
        const double q = p == M ? qm0 : q0[p / 5][p % 5];
        res.value[p] = q * res.scale[p];
        res.identified[p] = true;
    }
    for (int ch = 0; ch < 3; ++ch) {
        res.rms[ch] = sigma[ch];
    }
    // which parameters the data pin: the whitened Jacobian's normal matrix
    Eigen::MatrixXd JtJ = Eigen::MatrixXd::Zero(N_PARAMS, N_PARAMS);
    double tau = 1;
    if (P && res.samples[0] + res.samples[1] + res.samples[2] > 0) {
        ceres::CRSMatrix J;
        ceres::Problem::EvaluateOptions eo;
        std::vector<int> first;  // the columns of each block present
        for (double *b : {P->q[0], P->q[1], P->qm}) {
            if (P->problem.HasParameterBlock(b)) {
                eo.parameter_blocks.push_back(b);
                first.push_back(b == P->qm ? M : (b == P->q[0] ? W1 : W2));
            }
        }
        P->robust = false;  // the covariance of the whitened residuals (Gaussian noise: Huber's quadratic part)
        P->problem.Evaluate(eo, nullptr, nullptr, nullptr, &J);
        Eigen::MatrixXd Jd = Eigen::MatrixXd::Zero(J.num_rows, N_PARAMS);
        std::vector<int> col_of;  // Jacobian column -> parameter
        for (size_t b = 0; b < first.size(); ++b) {
            for (int j = 0; j < (first[b] == M ? 1 : 5); ++j) {
                col_of.push_back(first[b] + j);
            }
        }
        for (int r = 0; r < J.num_rows; ++r) {
            for (int k = J.rows[r]; k < J.rows[r + 1]; ++k) {
                Jd(r, col_of[(size_t)J.cols[k]]) = J.values[k];
            }
        }
        JtJ = Jd.transpose() * Jd;
        for (int ch = 0; ch < 3; ++ch) {
            std::vector<double> r = channel_residuals(*P, ch, 1.0);
            tau = std::max(tau, corr_time(r));
        }
    }
    P.reset();
    res.corr_time = tau;
    // a parameter nothing depends on
    std::vector<int> live;
    for (int p = 0; p < N_PARAMS; ++p) {
        if (!(JtJ(p, p) > 0)) {
            res.identified[p] = false;
            res.why[p] = "no data: nothing recorded depends on it (that motion never happened while holding)";
        } else {
            live.push_back(p);
        }
    }
    const int m = (int)live.size();
    res.correlation.assign(N_PARAMS, std::vector<double>(N_PARAMS, 0.0));
    if (m == 0) {
        return res;
    }
    Eigen::MatrixXd A(m, m);
    for (int a = 0; a < m; ++a) {
        for (int b = 0; b < m; ++b) {
            A(a, b) = JtJ(live[a], live[b]) / std::sqrt(JtJ(live[a], live[a]) * JtJ(live[b], live[b]));
        }
    }
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(A);
    const Eigen::VectorXd ev = es.eigenvalues();
    const double top = m > 0 ? ev(m - 1) : 1;
    Eigen::MatrixXd inv = Eigen::MatrixXd::Zero(m, m);
    for (int e = 0; e < m; ++e) {
        const Eigen::VectorXd u = es.eigenvectors().col(e);
        if (ev(e) < 1e-10 * top) {
            // a direction the data do not see: the parameters along it
            std::string with;
            for (int a = 0; a < m; ++a) {
                if (std::fabs(u(a)) > 0.3) {
                    with += std::string(with.empty() ? "" : ", ") + kKeys[live[a]];
                }
            }
            for (int a = 0; a < m; ++a) {
                if (std::fabs(u(a)) > 0.3 && res.identified[live[a]]) {
                    res.identified[live[a]] = false;
                    res.why[live[a]] = "rank: the data cannot tell " + with + " apart";
                }
            }
        } else {
            inv += u * u.transpose() / ev(e);
        }
    }
    for (int a = 0; a < m; ++a) {
        const int pa = live[a];
        const double sq = std::sqrt(inv(a, a) * tau / JtJ(pa, pa));
        res.sigma[pa] = sq * res.scale[pa];
        for (int b = 0; b < m; ++b) {
            res.correlation[pa][live[b]] = inv(a, b) / std::sqrt(inv(a, a) * inv(b, b));
        }
    }
    for (int a = 0; a < m; ++a) {
        const int pa = live[a];
        if (!res.identified[pa]) {
            continue;
        }
        for (int b = 0; b < m; ++b) {
            const int pb = live[b];
            if (pa != pb && std::fabs(res.correlation[pa][pb]) > o.max_correlation) {
                char t[160];
                std::snprintf(t, sizeof t, "correlation %.4f with %s: the data cannot tell them apart", res.correlation[pa][pb],
                              kKeys[pb]);
                res.identified[pa] = false;
                res.why[pa] = t;
            }
        }
        const double rel = res.sigma[pa] / std::max(std::fabs(res.value[pa]), 1e-12);
        if (res.identified[pa] && rel > o.max_rel_sigma) {
            char t[160];
            std::snprintf(t, sizeof t, "1 sigma is %.3g %% of the value (over %.3g %%): the excitation does not pin it",
                          100 * rel, 100 * o.max_rel_sigma);
            res.identified[pa] = false;
            res.why[pa] = t;
        }
    }
    return res;
}

void predictions(const Signals &s, const double v[N_PARAMS], std::vector<double> out[3])
{
    const size_t n = s.am.size();
    for (int i = 0; i < 2; ++i) {
        out[i].assign(n, NAN);
        const double *p = v + 5 * i;
        for (size_t k = 0; k < n; ++k) {
            if (s.axis_ok[i][k]) {
                out[i][k] = p[0] * s.a[i][k] + p[1] * s.d[i][k] + p[2] * s.dd[i][k] + p[3] * s.v[i][k] + p[4] * s.s[i][k];
            }
        }
    }
    out[2].assign(n, NAN);
    for (size_t k = 0; k < n; ++k) {
        if (s.payload_ok[k]) {
            out[2][k] = v[K1] * s.d[0][k] + v[C1] * s.dd[0][k] + v[K2] * s.d[1][k] + v[C2] * s.dd[1][k];
        }
    }
}

}  // namespace tandem::calib
