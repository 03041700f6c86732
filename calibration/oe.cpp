#include "oe.hpp"

#include <cmath>
#include <map>

#include "fit.hpp"

namespace tandem::calib {
namespace {

constexpr int kSubsteps = 32;
constexpr double kOutlier = 3;  // a window whose whitened rms is over this many times the median one is dropped
constexpr double kUm = 1e-6, kMmS = 1e-3;  // the windows' start offsets are fitted in um and mm/s

struct Window {
    const double *x1, *x2, *d1, *d2, *f1, *f2;  // f_i: the motor force over each substep
    int n;
    double h, sc[N_PARAMS], z0[6], o2;
    const double *sigma;  // SystemOe's: a pass reweights them

    template <typename T>
    bool operator()(const T *q, const T *dz, const T *do2, T *r) const
    {
        T p[N_PARAMS];
        for (int j = 0; j < N_PARAMS; ++j) {
            p[j] = q[j] * sc[j];
        }
        if (p[W1] <= 0.0 || p[W2] <= 0.0 || p[M] <= 0.0) {
            return false;
        }
        const T O2 = o2 + do2[0] * kUm;
        // the state: x_1, v_1, x_2, v_2, y, v_y
        T x[2] = {z0[0] + dz[0] * kUm, z0[2] + dz[2] * kUm}, v[2] = {z0[1] + dz[1] * kMmS, z0[3] + dz[3] * kMmS};
        T y = z0[4] + dz[4] * kUm, vy = z0[5] + dz[5] * kMmS;
        const double hs = h / kSubsteps;
        const int base[2] = {W1, W2};
        const double w[kOeOutputs] = {1 / sigma[0], 1 / sigma[1], 1 / sigma[2], 1 / sigma[3]};
        for (int j = 0; j < n; ++j) {
            r[kOeOutputs * j + 0] = (x1[j] - x[0]) * w[0];
            r[kOeOutputs * j + 1] = (x2[j] - x[1]) * w[1];
            r[kOeOutputs * j + 2] = (d1[j] - (x[0] - y)) * w[2];
            r[kOeOutputs * j + 3] = (d2[j] - (x[1] - O2 - y)) * w[3];
            if (j + 1 == n) {
                break;
            }
            for (int s = 0; s < kSubsteps; ++s) {
                const double u[2] = {f1[kSubsteps * j + s], f2[kSubsteps * j + s]};
                const T d[2] = {x[0] - y, x[1] - O2 - y};
                T spring[2];
                for (int i = 0; i < 2; ++i) {
                    const T *a = p + base[i];  // W, k, c, b, f_c
                    spring[i] = a[1] * d[i] + a[2] * (v[i] - vy);
                    const T free = v[i] + hs * (u[i] - spring[i] - a[3] * v[i]) / a[0];
                    const T cap = hs * a[4] / a[0];  // the velocity Coulomb friction can take away in a substep
                    v[i] = free > cap ? free - cap : (free < -cap ? free + cap : T(0.0));
                }
                vy = vy + hs * (spring[0] + spring[1]) / p[M];
                x[0] = x[0] + hs * v[0];
                x[1] = x[1] + hs * v[1];
                y = y + hs * vy;
            }
        }
        return true;
    }
};

}  // namespace

SystemOe system_windows(const Signals &s, int length, double current_bw_hz)
{
    SystemOe oe;
    oe.length = length;
    const size_t n = s.payload_ok.size();
    double sum = 0;
    long cnt = 0;
    for (size_t k = 0; k < n;) {
        if (!s.payload_ok[k]) {
            ++k;
            continue;
        }
        size_t e = k;
        for (; e < n && s.payload_ok[e]; ++e) {
            sum += (s.x_raw[1][e] - s.d_raw[1][e]) - (s.x_raw[0][e] - s.d_raw[0][e]);
            ++cnt;
        }
        for (size_t w = k; w + (size_t)length <= e; w += (size_t)length) {
            oe.start.push_back(w);
        }
        k = e;
    }
    oe.o2 = cnt ? sum / (double)cnt : 0.0;
    oe.dz.assign(oe.start.size(), {0, 0, 0, 0, 0, 0});
    oe.live.assign(oe.start.size(), 1);
    // the motor force over each substep: the drive's current loop (first
    // order) after the command it holds over each sample
    const double hs = s.period / kSubsteps, tau = 1 / (2 * M_PI * current_bw_hz), e = std::exp(-hs / tau);
    for (int i = 0; i < 2; ++i) {
        oe.fsub[i].assign(n * kSubsteps, 0.0);
        double now = 0;
        for (size_t k = 0; k < n; ++k) {
            const double cmd = s.f_raw[i][k];
            for (int j = 0; j < kSubsteps; ++j) {
                oe.fsub[i][k * kSubsteps + (size_t)j] = cmd + (now - cmd) * (tau / hs) * (1 - e);
                now = cmd + (now - cmd) * e;
            }
        }
    }
    return oe;
}

void add_system_oe(ceres::Problem &problem, SystemOe &oe, const Signals &s, double *q, const double *sc)
{
    oe.blocks.clear();
    for (size_t w = 0; w < oe.start.size(); ++w) {
        const size_t k = oe.start[w];
        auto *win = new Window{};
        *win = Window{&s.x_raw[0][k], &s.x_raw[1][k], &s.d_raw[0][k], &s.d_raw[1][k], &oe.fsub[0][k * kSubsteps], &oe.fsub[1][k * kSubsteps],
                      oe.length, s.period, {}, {}, oe.o2, oe.sigma};
        std::copy(sc, sc + N_PARAMS, win->sc);
        // the start as measured: the encoders, the low-passed rates, the
        // payload through arm 1 (the low-passed y is the mean through both
        // arms: arm 1's frame lies o_2 / 2 below it)
        const double z0[6] = {s.x_raw[0][k], s.v[0][k], s.x_raw[1][k], s.v[1][k], s.y[k] - 0.5 * oe.o2, s.vy[k]};
        std::copy(z0, z0 + 6, win->z0);
        auto *cf = new ceres::AutoDiffCostFunction<Window, ceres::DYNAMIC, N_PARAMS, 6, 1>(win, kOeOutputs * oe.length);
        oe.blocks.push_back(problem.AddResidualBlock(cf, nullptr, q, oe.dz[w].data(), &oe.do2));
    }
}

void system_oe_residuals(ceres::Problem &problem, const SystemOe &oe, std::vector<double> out[kOeOutputs])
{
    for (int c = 0; c < kOeOutputs; ++c) {
        out[c].clear();
    }
    if (oe.blocks.empty()) {
        return;
    }
    ceres::Problem::EvaluateOptions eo;
    eo.residual_blocks = oe.blocks;
    std::vector<double> r;
    double cost;
    problem.Evaluate(eo, &cost, &r, nullptr, nullptr);
    for (size_t j = 0; j + kOeOutputs <= r.size(); j += kOeOutputs) {
        for (int c = 0; c < kOeOutputs; ++c) {
            out[c].push_back(r[j + (size_t)c] * oe.sigma[c]);
        }
    }
}

// each window's whitened rms (every window is live yet)
static std::vector<double> window_scores(ceres::Problem &problem, SystemOe &oe)
{
    std::vector<double> r[kOeOutputs];
    system_oe_residuals(problem, oe, r);
    const size_t L = (size_t)oe.length;
    std::vector<double> score(oe.start.size(), 0.0);
    for (size_t w = 0; w < oe.start.size(); ++w) {
        double sum = 0;
        for (int c = 0; c < kOeOutputs; ++c) {
            for (size_t j = w * L; j < (w + 1) * L; ++j) {
                sum += r[c][j] * r[c][j] / (oe.sigma[c] * oe.sigma[c]);
            }
        }
        score[w] = std::sqrt(sum / (double)(L * kOeOutputs));
    }
    return score;
}

static double median(std::vector<double> v)
{
    std::nth_element(v.begin(), v.begin() + (long)v.size() / 2, v.end());
    return v[v.size() / 2];
}

double median_window_score(ceres::Problem &problem, SystemOe &oe) { return median(window_scores(problem, oe)); }

long drop_outlying_windows(ceres::Problem &problem, SystemOe &oe)
{
    const std::vector<double> score = window_scores(problem, oe);
    const double limit = kOutlier * median(score);
    long dropped = 0;
    std::vector<ceres::ResidualBlockId> blocks;
    for (size_t w = 0; w < oe.start.size(); ++w) {
        if (score[w] > limit) {
            problem.RemoveResidualBlock(oe.blocks[w]);
            problem.RemoveParameterBlock(oe.dz[w].data());
            oe.live[w] = 0;
            ++dropped;
        } else {
            blocks.push_back(oe.blocks[w]);
        }
    }
    oe.blocks = blocks;
    return dropped;
}

Eigen::MatrixXd normal_matrix(ceres::Problem &problem, const BlockMap &map,
                              const std::function<double(ceres::ResidualBlockId, int row)> &tau)
{
    ceres::Problem::EvaluateOptions eo;
    std::vector<int> col_param;  // a global column -> its parameter (-1: a nuisance)
    for (size_t b = 0; b < map.global.size(); ++b) {
        eo.parameter_blocks.push_back(map.global[b]);
        col_param.insert(col_param.end(), map.param[b].begin(), map.param[b].end());
    }
    const int G = (int)col_param.size(), L = map.local_size;
    eo.parameter_blocks.insert(eo.parameter_blocks.end(), map.local.begin(), map.local.end());
    problem.GetResidualBlocks(&eo.residual_blocks);
    std::vector<double> weight;  // per row
    for (auto id : eo.residual_blocks) {
        const int nr = problem.GetCostFunctionForResidualBlock(id)->num_residuals();
        for (int j = 0; j < nr; ++j) {
            weight.push_back(1 / tau(id, j));
        }
    }
    ceres::CRSMatrix J;
    problem.Evaluate(eo, nullptr, nullptr, nullptr, &J);
    const size_t nl = map.local.size();
    Eigen::MatrixXd Agg = Eigen::MatrixXd::Zero(G, G);
    std::vector<Eigen::MatrixXd> All(nl, Eigen::MatrixXd::Zero(L, L)), Alg(nl, Eigen::MatrixXd::Zero(L, G));
    for (int r = 0; r < J.num_rows; ++r) {
        const double wr = weight[(size_t)r];
        for (int a = J.rows[r]; a < J.rows[r + 1]; ++a) {
            const int ca = J.cols[a];
            for (int b = J.rows[r]; b < J.rows[r + 1]; ++b) {
                const int cb = J.cols[b];
                const double v = wr * J.values[a] * J.values[b];
                if (ca < G && cb < G) {
                    Agg(ca, cb) += v;
                } else if (ca >= G && cb >= G) {  // one local block per row
                    All[(size_t)(ca - G) / (size_t)L]((ca - G) % L, (cb - G) % L) += v;
                } else if (ca >= G) {
                    Alg[(size_t)(ca - G) / (size_t)L]((ca - G) % L, cb) += v;
                }
            }
        }
    }
    for (size_t l = 0; l < nl; ++l) {  // each local block eliminated
        Agg -= Alg[l].transpose() * All[l].ldlt().solve(Alg[l]);
    }
    std::vector<int> fit, nuis;
    for (int c = 0; c < G; ++c) {
        (col_param[c] >= 0 ? fit : nuis).push_back(c);
    }
    Eigen::MatrixXd S(fit.size(), fit.size());
    for (size_t a = 0; a < fit.size(); ++a) {
        for (size_t b = 0; b < fit.size(); ++b) {
            S(a, b) = Agg(fit[a], fit[b]);
        }
    }
    if (!nuis.empty()) {  // then the global nuisances
        Eigen::MatrixXd Nn(nuis.size(), nuis.size()), Nf(nuis.size(), fit.size());
        for (size_t a = 0; a < nuis.size(); ++a) {
            for (size_t b = 0; b < nuis.size(); ++b) {
                Nn(a, b) = Agg(nuis[a], nuis[b]);
            }
            for (size_t b = 0; b < fit.size(); ++b) {
                Nf(a, b) = Agg(nuis[a], fit[b]);
            }
        }
        S -= Nf.transpose() * Nn.ldlt().solve(Nf);
    }
    Eigen::MatrixXd out = Eigen::MatrixXd::Zero(N_PARAMS, N_PARAMS);
    for (size_t a = 0; a < fit.size(); ++a) {
        for (size_t b = 0; b < fit.size(); ++b) {
            out(col_param[fit[a]], col_param[fit[b]]) = S(a, b);
        }
    }
    return out;
}

}  // namespace tandem::calib
