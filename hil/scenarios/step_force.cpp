// step-force (thesis Sim IV on the testbed): a constant force scenario.force
// on the payload from the action on, held scenario.hold; the controller is
// not told. Judged: the payload's steady displacement is the set compliance
// F / (M K_pmd); the springs then carry -F by the feedback share on top of the
// squeeze.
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
};

TANDEM_KIND(StepForce);

}  // namespace
}  // namespace tandem
