#include "fit.hpp"
#include "judge.hpp"
#include "oe.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>

#include <Eigen/Dense>
#include <ceres/ceres.h>

#include "stats.hpp"

namespace tandem::calib {
namespace {

const char *kKeys[N_PARAMS] = {"model.W1", "model.k1", "model.c1", "model.viscous1", "model.coulomb1", "model.W2",
                               "model.k2", "model.c2", "model.viscous2", "model.coulomb2", "model.M"};
const char *kUnits[N_PARAMS] = {"kg", "N/m", "N*s/m", "N*s/m", "N", "kg", "N/m", "N*s/m", "N*s/m", "N", "kg"};
// the smallest scale a parameter is fitted on (a nominal of 0 still gets one)
const double kFloor[N_PARAMS] = {0.1, 10, 0.1, 0.1, 0.1, 0.1, 10, 0.1, 0.1, 0.1, 0.01};
// the precision a calibration from a designed recording is held to (docs/calibration.md): k 0.5 %, W and
// M 2 %, the viscous terms 5 %, Coulomb friction 10 %
const double kBound[N_PARAMS] = {0.02, 0.005, 0.05, 0.05, 0.10, 0.02, 0.005, 0.05, 0.05, 0.10, 0.02};

// The residuals are linear in the parameters: each is a row of constant
// coefficients (its terms by the parameters' scales, whitened) less a
// target, so the Jacobian is that row, given analytically. Each parameter is
// its own (scalar) block, so a row's Jacobian holds only the five parameters
// its equation has, and rows go in chunks (a few thousand residuals per Ceres
// block, not one block per sample: the per-block overhead dominated the
// solve), stored column by column so that each column is one pass over
// contiguous memory. The Huber loss is applied per residual inside the
// chunk, as sqrt(rho(r^2)) with its sign: the same objective, sum rho(r^2),
// that a HuberLoss on one-residual blocks minimises.
constexpr double kHuber = 1.345;  // in units of the channel's sigma
constexpr int kChunk = 2048;
constexpr int kTerms = 5;         // the parameters in each channel's equation

class Rows : public ceres::SizedCostFunction<ceres::DYNAMIC, 1, 1, 1, 1, 1> {
public:
    explicit Rows(const bool *robust) : robust_(robust) {}
    void add(const double *c, double y)
    {
        for (int j = 0; j < kTerms; ++j) {
            c_[j].push_back(c[j]);
        }
        y_.push_back(y);
        set_num_residuals((int)y_.size());
    }
    bool full() const { return y_.size() >= (size_t)kChunk; }
    bool Evaluate(double const *const *q, double *r, double **jac) const override
    {
        const size_t n = y_.size();
        for (size_t k = 0; k < n; ++k) {
            r[k] = -y_[k];
        }
        for (int j = 0; j < kTerms; ++j) {
            const double qj = q[j][0], *c = c_[j].data();
            for (size_t k = 0; k < n; ++k) {
                r[k] += c[k] * qj;
            }
        }
        if (*robust_) {
            for (size_t k = 0; k < n; ++k) {
                const double raw = r[k];
                if (std::fabs(raw) > kHuber) {
                    r[k] = std::copysign(std::sqrt(2 * kHuber * std::fabs(raw) - kHuber * kHuber), raw);
                }
            }
        }
        for (int j = 0; jac && j < kTerms; ++j) {
            const double *c = c_[j].data();
            for (size_t k = 0; jac[j] && k < n; ++k) {
                // d r / d raw: kHuber / |r| where the loss is linear (there
                // |r| > kHuber, as |raw| > kHuber), 1 where it is quadratic
                const double slope = *robust_ && std::fabs(r[k]) > kHuber ? kHuber / std::fabs(r[k]) : 1.0;
                jac[j][k] = c[k] * slope;
            }
        }
        return true;
    }

private:
    const bool *robust_;
    std::vector<double> c_[kTerms], y_;
};

// the parameters of each channel's equation, in the order of its coefficients
const int kTermsOf[3][kTerms] = {{W1, K1, C1, B1, FC1}, {W2, K2, C2, B2, FC2}, {K1, C1, K2, C2, M}};

// channel ch's terms at sample k, in kTermsOf's order (fit.hpp's equations;
// the payload's with the springs' side moved over: M x''_m - sum(k d + c d') = 0)
void terms(const Signals &s, int ch, size_t k, double out[kTerms])
{
    if (ch < 2) {
        const double e[kTerms] = {s.a[ch][k], s.d[ch][k], s.dd[ch][k], s.v[ch][k], s.s[ch][k]};
        std::copy(e, e + kTerms, out);
    } else {
        const double e[kTerms] = {-s.d[0][k], -s.dd[0][k], -s.d[1][k], -s.dd[1][k], s.am[k]};
        std::copy(e, e + kTerms, out);
    }
}

struct Problem {
    double sc[N_PARAMS];
    double q[N_PARAMS];  // each parameter over its scale
    bool robust = false;  // the Huber loss on (off: the plain residuals, for the channels' rms)
    int threads = 1;      // Ceres'
    ceres::Problem problem;
    std::vector<ceres::ResidualBlockId> blocks[3];
    long rows[3] = {0, 0, 0};
};

// the residual blocks of one pass, weighted 1 / sigma per channel
void build(Problem &P, const Signals &s, const double sigma[3], bool robust, int channels = 3)
{
    P.robust = robust;
    const size_t n = s.am.size();
    for (int ch = 0; ch < channels; ++ch) {
        const bool axis = ch < 2;
        const int *t = kTermsOf[ch];
        std::vector<double *> params;
        for (int j = 0; j < kTerms; ++j) {
            params.push_back(&P.q[t[j]]);
        }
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
                chunk = new Rows(&P.robust);
            }
            double c[kTerms];  // the equation's terms by their parameters' scales, whitened
            terms(s, ch, k, c);
            for (int j = 0; j < kTerms; ++j) {
                c[j] *= P.sc[t[j]] * w;
            }
            chunk->add(c, axis ? s.u[ch][k] * w : 0);
            ++P.rows[ch];
            if (chunk->full()) {
                flush();
            }
        }
        flush();
    }
}

// every parameter the problem has bounded below by zero (masses, stiffness,
// damping and friction are not negative)
void bound_positive(Problem &P)
{
    for (double &q : P.q) {
        if (P.problem.HasParameterBlock(&q)) {
            P.problem.SetParameterLowerBound(&q, 0, 0.0);
        }
    }
}

// Solves one pass. The objective is convex (linear residuals under a convex
// loss), so where its unbounded minimum has every parameter >= 0 that is the
// bounded minimum too; only where it does not is the problem solved again
// with the bounds, from the pass's (feasible) start. Ceres' bounded trust
// region evaluates the Jacobian twice per step (its projected line search),
// so the unbounded solve first costs one more solve where a bound matters and
// saves a third where none does. Returns the iterations, both solves; `free` gets
// the unbounded minimum, `failure` Ceres' message where a solve gave no usable
// solution.
int solve(Problem &P, const double start[N_PARAMS], double free[N_PARAMS], std::string &failure)
{
    ceres::Solver::Options so;
    // scalar blocks, five per row: the normal equations from the sparse rows
    // cost half the dense ones and skip the zeros (dense where this Ceres has
    // no sparse library)
    so.linear_solver_type = ceres::IsSparseLinearAlgebraLibraryTypeAvailable(so.sparse_linear_algebra_library_type)
                                ? ceres::SPARSE_NORMAL_CHOLESKY
                                : ceres::DENSE_NORMAL_CHOLESKY;
    so.num_threads = P.threads;  // chunks evaluated in parallel
    so.jacobi_scaling = false;               // each parameter is fitted over its scale: the columns are O(1) already
    so.initial_trust_region_radius = 1e10;  // the residuals are linear: a Gauss-Newton step at once
    so.logging_type = ceres::SILENT;
    so.max_num_iterations = 100;
    so.function_tolerance = 1e-9;  // 1e-5 of a value at most, 0.002 sigma (measured)
    so.parameter_tolerance = 1e-9;
    so.gradient_tolerance = 1e-10;
    ceres::Solver::Summary sum;
    ceres::Solve(so, &P.problem, &sum);
    int iterations = (int)sum.iterations.size();
    std::copy(P.q, P.q + N_PARAMS, free);
    if (sum.IsSolutionUsable() && std::any_of(P.q, P.q + N_PARAMS, [](double q) { return q < 0; })) {
        std::copy(start, start + N_PARAMS, P.q);
        bound_positive(P);
        ceres::Solve(so, &P.problem, &sum);
        iterations += (int)sum.iterations.size();
    }
    if (!sum.IsSolutionUsable()) {
        failure = sum.message;
    }
    return iterations;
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

}  // namespace

const char *param_key(int p) { return kKeys[p]; }
const char *param_unit(int p) { return kUnits[p]; }
double param_floor(int p) { return kFloor[p]; }
double param_bound(int p) { return kBound[p]; }

FitResult fit(const Signals &s, const double nominal[N_PARAMS], const FitOptions &o)
{
    FitResult res{};
    double sigma[3] = {0.1, 0.1, 0.1};  // N: a first guess, measured after the first pass
    double q0[N_PARAMS];
    std::fill(q0, q0 + N_PARAMS, 1.0);
    double seconds = 0;
    for (int p = 0; p < N_PARAMS; ++p) {
        res.scale[p] = std::max(std::fabs(nominal[p]), kFloor[p]);
    }
    std::unique_ptr<Problem> P;
    for (int pass = 0; pass < 2; ++pass) {
        P = std::make_unique<Problem>();
        P->threads = o.threads;
        std::copy(res.scale, res.scale + N_PARAMS, P->sc);
        std::copy(q0, q0 + N_PARAMS, P->q);
        build(*P, s, sigma, o.robust && pass == 1);
        for (int ch = 0; ch < 3; ++ch) {
            res.samples[ch] = P->rows[ch];
        }
        if (res.samples[0] + res.samples[1] + res.samples[2] == 0) {
            break;
        }
        const auto t0 = std::chrono::steady_clock::now();
        double free[N_PARAMS];
        std::string failure;
        res.iterations += solve(*P, q0, free, failure);
        seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (!failure.empty()) {  // nothing to give: every parameter named with why
            for (int p = 0; p < N_PARAMS; ++p) {
                res.nominal[p] = nominal[p];
                res.why[p] = "the solver found no usable solution: " + failure;
            }
            res.solve_s = seconds;
            return res;
        }
        for (int p = 0; p < N_PARAMS; ++p) {
            res.free[p] = free[p] * res.scale[p];
        }
        std::copy(P->q, P->q + N_PARAMS, q0);
        for (int ch = 0; ch < 3; ++ch) {
            const double r = rms(channel_residuals(*P, ch, sigma[ch]));
            sigma[ch] = r > 0 ? r : sigma[ch];
        }
    }
    res.solve_s = seconds;
    for (int p = 0; p < N_PARAMS; ++p) {
        res.nominal[p] = nominal[p];
        res.value[p] = q0[p] * res.scale[p];
        res.identified[p] = true;
    }
    for (int ch = 0; ch < 3; ++ch) {
        res.rms[ch] = sigma[ch];
    }
    // which parameters the data pin: the whitened Jacobian's normal matrix,
    // each channel's rows by its residuals' correlation time
    Eigen::MatrixXd JtJ = Eigen::MatrixXd::Zero(N_PARAMS, N_PARAMS);
    double tau = 1;
    if (P && res.samples[0] + res.samples[1] + res.samples[2] > 0) {
        P->robust = false;  // the covariance of the whitened residuals (Gaussian noise: Huber's quadratic part)
        for (int ch = 0; ch < 3; ++ch) {
            tau = std::max(tau, corr_time(channel_residuals(*P, ch, 1.0)));
        }
        BlockMap map;
        for (int p = 0; p < N_PARAMS; ++p) {
            if (P->problem.HasParameterBlock(&P->q[p])) {
                map.global.push_back(&P->q[p]);
                map.param.push_back({p});
            }
        }
        JtJ = normal_matrix(P->problem, map, [tau](ceres::ResidualBlockId, int) { return tau; });
        if (o.method == FitOptions::OUTPUT_ERROR && res.samples[0] > 0 && res.samples[1] > 0 && res.samples[2] > 0) {
            output_error(res, s, o, q0, JtJ);
        }
    }
    P.reset();
    res.corr_time = tau;
    judge(res, JtJ, o);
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
