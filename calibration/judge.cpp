// judge.cpp - which parameters a fit's data pin, and how well: the 1 sigma
// of each from the whitened Jacobian's normal matrix (by the residuals'
// correlation time), the correlations, and for each parameter the data do
// not pin, why (no data, scale, rank, a weak direction, correlation,
// relative sigma).
#include "judge.hpp"

#include <cmath>
#include <cstdio>

namespace tandem::calib {

namespace {

// A direction of the normalised normal matrix far weaker than the strongest,
// though not null: the data pin that combination of parameters by a small
// share of its signal (sqrt of the eigenvalue). The 1 sigma along it is
// honest about the noise, but an effect the model lacks (a friction law a
// little off, a delay) projects onto it amplified by 1/sqrt(eigenvalue), and
// comes out as bias. Measured: a transport log (one move, one way) has one
// at 4e-7 (the squeeze k_i d_i constant, the Coulomb term constant: k, M and
// f_c 10 % off at 5 sigma); identify logs have none below 9e-4 (a light
// payload's k1/k2, identified to 0.01 %).
void weak_directions(FitResult &res, const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> &es,
                     const Eigen::MatrixXd &inv, const std::vector<int> &live, const FitOptions &o)
{
    const Eigen::VectorXd ev = es.eigenvalues();
    const int m = (int)live.size();
    const double top = ev(m - 1);
    res.weakest = ev(0) / top;
    std::vector<double> inflation((size_t)m, 0.0);
    double worst = 1;
    for (int e = 0; e < m; ++e) {
        if (ev(e) < 1e-10 * top || ev(e) >= o.weak_eigen * top) {
            continue;  // null (the rank rule's) or strong enough
        }
        worst = std::min(worst, ev(e) / top);
        for (int a = 0; a < m; ++a) {
            inflation[(size_t)a] += es.eigenvectors()(a, e) * es.eigenvectors()(a, e) / ev(e);  // its share of the VIF
        }
    }
    // refused: a parameter the weak directions inflate much, or one whose
    // variance is mostly theirs (a transport log's W_i: inflated 3-8 times,
    // 70-90 % of its variance, 0.6-0.8 % off at 4 sigma)
    std::vector<char> weak((size_t)m, 0);
    for (int a = 0; a < m; ++a) {  // inv(a, a): its whole variance inflation, the null directions left out
        weak[(size_t)a] = inflation[(size_t)a] > o.weak_vif || inflation[(size_t)a] > o.weak_share * inv(a, a);
    }
    std::string with;
    for (int a = 0; a < m; ++a) {
        if (weak[(size_t)a]) {
            with += std::string(with.empty() ? "" : ", ") + param_key(live[a]);
        }
    }
    for (int a = 0; a < m; ++a) {
        const int p = live[a];
        if (weak[(size_t)a] && res.identified[p]) {
            char t[400];
            std::snprintf(t, sizeof t, "weak: the recording pins %s only together, by %.2g %% of their signal (an "
                          "eigenvalue %.2g of the normal matrix's largest); what the model lacks comes out there as "
                          "bias the 1 sigma does not hold (record a designed excitation: ./tandem hil run identify)",
                          with.c_str(), 100 * std::sqrt(worst), worst);
            res.identified[p] = false;
            res.why[p] = t;
        }
    }
}

}  // namespace

void judge(FitResult &res, const Eigen::MatrixXd &JtJ, const FitOptions &o)
{
    if (res.samples[0] + res.samples[1] == 0 && res.samples[2] > 0) {
        // the payload's equation alone is homogeneous in M, k_i, c_i: with no
        // motion of the arms nothing sets the forces' scale (a fit finds 0)
        for (int p : {K1, C1, K2, C2, M}) {
            res.identified[p] = false;
            res.why[p] = "scale: the arms never moved while holding, so nothing recorded sets the forces' scale; the "
                         "payload's equation pins only the ratios k_i/M and c_i/M";
        }
    }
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
        return;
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
                    with += std::string(with.empty() ? "" : ", ") + param_key(live[a]);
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
    weak_directions(res, es, inv, live, o);
    res.model_error = res.oe_windows ? o.oe_model_error : o.ee_model_error;
    for (int a = 0; a < m; ++a) {
        const int pa = live[a];
        const double sq = std::sqrt(inv(a, a) / JtJ(pa, pa));
        res.sigma[pa] = std::hypot(sq * res.scale[pa], res.model_error * res.value[pa]);
        for (int b = 0; b < m; ++b) {
            res.correlation[pa][live[b]] = inv(a, b) / std::sqrt(inv(a, a) * inv(b, b));
        }
    }
    for (int a = 0; a < m; ++a) {
        const int pa = live[a];
        if (!res.identified[pa]) {
            continue;
        }
        // held at its bound while the data ask for a value well below zero:
        // something the model lacks acts as a negative one; no value for it
        if (res.value[pa] <= 1e-9 * res.scale[pa] && res.free[pa] < -3 * res.sigma[pa]) {
            char t[240];
            std::snprintf(t, sizeof t, "the data ask for %.3g %s, %.1f sigma below zero (held at 0): something the "
                          "model lacks acts as a negative one", res.free[pa], param_unit(pa),
                          -res.free[pa] / res.sigma[pa]);
            res.identified[pa] = false;
            res.why[pa] = t;
            continue;
        }
        // relative to the value, or to the smallest magnitude of the parameter
        // that matters (param_floor) where that is larger: a parameter the data
        // pin near zero (a rail with no viscous friction, 0.006 +- 0.014 N*s/m)
        // is a value, not a refusal
        const double rel = res.sigma[pa] / std::max(std::fabs(res.value[pa]), param_floor(pa));
        if (rel <= o.max_rel_sigma) {
            continue;
        }
        // The 1 sigma is the marginal one: it already holds what a correlation
        // with another parameter costs. A correlation alone refuses nothing the
        // data pin (a light payload: k1 and k2 correlate at 0.998 through the
        // payload's equation, yet each is known to 0.004 %); where the 1 sigma
        // is too large, the reason names the correlation that inflates it.
        int with = -1;
        for (int b = 0; b < m; ++b) {
            const int pb = live[b];
            if (pa != pb && std::fabs(res.correlation[pa][pb]) > o.max_correlation &&
                (with < 0 || std::fabs(res.correlation[pa][pb]) > std::fabs(res.correlation[pa][with]))) {
                with = pb;
            }
        }
        char t[240];
        if (with >= 0) {
            std::snprintf(t, sizeof t, "1 sigma is %.3g %% of the value (over %.3g %%): correlation %.4f with %s, the data "
                          "cannot tell them apart", 100 * rel, 100 * o.max_rel_sigma, res.correlation[pa][with],
                          param_key(with));
        } else {
            std::snprintf(t, sizeof t, "1 sigma is %.3g %% of the value (over %.3g %%): the excitation does not pin it",
                          100 * rel, 100 * o.max_rel_sigma);
        }
        res.identified[pa] = false;
        res.why[pa] = t;
    }
}

}  // namespace tandem::calib
