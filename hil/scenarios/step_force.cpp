// step-force (thesis Sim IV on the testbed): a constant force scenario.force
// on the payload from the action on, held scenario.hold; the controller is
// not told. Judged: the payload's steady displacement is the set compliance
// F / (M K_pmd); the springs then carry -F by the feedback share on top of the
// squeeze.
#include <algorithm>
#include <cmath>

#include "derive.hpp"
#include "judge.hpp"
#include "timing.hpp"

namespace tandem {
namespace {

class StepForce : public Kind {
public:
    std::string name() const override { return "step-force"; }
    std::vector<std::string> scenario_keys() const override { return {"force", "hold"}; }
    std::vector<std::string> check_keys() const override { return {"deviation_rel", "deflection_rel"}; }
    void derive(Derivation &d) const override { derive_force(d, true); }
    std::unique_ptr<Action> act(Host &host, const Params &p, double) const override
    {
        host.external_force(p.get("scenario.force"));
        host.event("scenario",
                   strf("external force %g N on the payload (the controller is not told)", p.get("scenario.force")));
        return std::make_unique<Action>(p.get("scenario.hold"));
    }
    void judge(const Record &r, const Checks &c, Report &rep) const override
    {
        const Params &p = r.p;
        const int b = r.size();
        const double F = p.get("scenario.force"), M = true_M(p), f_in = p.get("ctl.f_in");
        const int steady = cycles(kSteadyWindow);
        auto dx = r.slice(b - steady, b, [&](const Sample &, int k) { return -payload_error(r, k); });
        auto d1 = r.slice(b - steady, b, [](const Sample &s, int) { return s.truth.defl[0]; });
        auto d2 = r.slice(b - steady, b, [](const Sample &s, int) { return s.truth.defl[1]; });
        const double dev = mean_tail(dx, steady), dev_exp = F / (M * p.get("ctl.kpmd"));
        // at rest the arms carry F_md = -F between them by the feedback share
        const double a_fb = allocation(p).fb;
        const double f1 = a_fb * (-F) + f_in, f2 = (1 - a_fb) * (-F) - f_in;
        const double d1_exp = f1 / true_k(p, 0), d2_exp = f2 / true_k(p, 1);
        const double m1 = mean_tail(d1, steady), m2 = mean_tail(d2, steady);
        rep.figure(fig::steady_deviation_m, dev);
        rep.figure(fig::expected_deviation_m, dev_exp);
        rep.figure(fig::spring_deflection_m, {m1, m2});
        rep.figure(fig::expected_spring_deflection_m, {d1_exp, d2_exp});
        const double tol = c["deviation_rel"], tol_d = c["deflection_rel"];
        rep.check(std::fabs(dev - dev_exp) <= tol * std::fabs(dev_exp),
                  strf("steady deviation %.4f mm, F/(M K_pmd) = %.4f mm (within %.0f %%)", dev * 1e3, dev_exp * 1e3,
                       tol * 100));
        rep.check(std::fabs(m1 - d1_exp) <= tol_d * std::fabs(d1_exp) && std::fabs(m2 - d2_exp) <= tol_d * std::fabs(d2_exp),
                  strf("spring deflections %.4f / %.4f mm, expected %.4f / %.4f mm (within %.0f %%)", m1 * 1e3,
                       m2 * 1e3, d1_exp * 1e3, d2_exp * 1e3, tol_d * 100));
    }
    // On a rig the push is the operator's: found where the springs' net force on the payload (k_1 d_1 +
    // k_2 d_2 on the model, -F once pushed) leaves its level before the action by half of F, the right way,
    // and still there at the end. The payload sensor's steady displacement from just before it against the
    // set compliance F / (M K_pmd) of the model, each deflection against its share of -F on the squeeze.
    void judge_on_rig(const Record &r, const Checks &c, Report &rep) const override
    {
        const Params &p = r.p;
        const Testbed t(p);
        const int n = r.size(), a = r.action_cycle, steady = cycles(kSteadyWindow), w = cycles(kBeforeChange);
        const double F = p.get("scenario.force");
        auto mean = [&](int from, int to, int what) {  // 0, 1: a deflection; 2: the payload; 3: the springs' net
            double sum = 0;
            for (int k = from; k < to; ++k) {
                const Sample &s = r.samples[k];
                sum += what == 2 ? s.sensed_xm
                                 : what == 3 ? t.k[0] * s.sensed_defl[0] + t.k[1] * s.sensed_defl[1] : s.sensed_defl[what];
            }
            return sum / std::max(1, to - from);
        };
        const double level = mean(std::max(0, a - w), a, 3);
        auto pushed = [&](int from, int to) { return (level - mean(from, to, 3)) * (F < 0 ? -1 : 1) >= 0.5 * std::fabs(F); };
        int onset = -1;
        for (int k = std::max(a, w); k + kSensorMean <= n && onset < 0; ++k) {
            if (pushed(k, k + kSensorMean)) {
                onset = k;
            }
        }
        if (onset < 0 || onset + steady > n - steady || !pushed(n - steady, n)) {
            rep.check(false, strf("no push of %g N along the rail seen on the springs after the action and held to the "
                                  "end (their net force moved %.3f N by the last %.1f s)",
                                  F, level - mean(std::max(a, n - steady), n, 3), kSteadyWindow));
            return;
        }
        const double dev = mean(n - steady, n, 2) - mean(onset - w, onset, 2), dev_exp = F / (t.M * p.get("ctl.kpmd"));
        const double a_fb = allocation(p).fb;
        const double d_exp[2] = {(a_fb * (-F) + t.f_in) / t.k[0], ((1 - a_fb) * (-F) - t.f_in) / t.k[1]};
        const double d[2] = {mean(n - steady, n, 0), mean(n - steady, n, 1)};
        rep.figure(fig::steady_deviation_m, dev);
        rep.figure(fig::expected_deviation_m, dev_exp);
        rep.figure(fig::spring_deflection_m, {d[0], d[1]});
        rep.figure(fig::expected_spring_deflection_m, {d_exp[0], d_exp[1]});
        const double tol = c["deviation_rel"], tol_d = c["deflection_rel"];
        rep.check(std::fabs(dev - dev_exp) <= tol * std::fabs(dev_exp),
                  strf("compliance: the payload sensor moved %.4f mm under the push, F/(M K_pmd) = %.4f mm on the "
                       "model (within %.0f %%)", dev * 1e3, dev_exp * 1e3, tol * 100));
        rep.check(std::fabs(d[0] - d_exp[0]) <= tol_d * std::fabs(d_exp[0]) &&
                      std::fabs(d[1] - d_exp[1]) <= tol_d * std::fabs(d_exp[1]),
                  strf("spring deflections %.4f / %.4f mm, expected %.4f / %.4f mm (within %.0f %%)", d[0] * 1e3,
                       d[1] * 1e3, d_exp[0] * 1e3, d_exp[1] * 1e3, tol_d * 100));
    }
};

TANDEM_KIND(StepForce);

}  // namespace
}  // namespace tandem
