// insert: carry the payload into the fixture wall and press. The target is
// placed beyond the wall by what the set compliance and the wall's stiffness
// give for scenario.force: press = F (1 / (M K_pmd) + 1 / k_wall). Judged: the
// contact force at rest is K_pm (x_md - contact) / (1 + K_pm / k_wall).
#include <cmath>

#include "judge.hpp"

namespace tandem {
namespace {

double contact_x(const Params &p) { return p.get("plant.wall_x") - p.get("plant.payload_width") / 2; }

class Insert : public Kind {
public:
    std::string name() const override { return "insert"; }
    std::vector<std::string> check_keys() const override { return {"contact_force_rel"}; }
    double act(Host &host, const Params &p, double rest_x) const override
    {
        const double kpm = p.get("model.M") * p.get("ctl.kpmd");
        const double press = p.get("scenario.force") * (1 / kpm + 1 / p.get("plant.wall_k"));
        const double target = contact_x(p) + press;
        host.move(target - rest_x, true);
        host.event("scenario", strf("insert: target %.6g m, wall contact at %.6g m", target, contact_x(p)));
        return p.get("scenario.duration") + p.get("scenario.hold");
    }
    void judge(const Record &r, const Checks &c, Report &rep) const override
    {
        const Params &p = r.p;
        const int b = r.size();
        auto fw = r.slice(b - 500, b, [](const Sample &s, int) { return -s.truth.f_wall; });
        const double kpm = p.get("model.M") * p.get("ctl.kpmd"), kw = p.get("plant.wall_k");
        const double xmd = r.target.final_x(), contact = contact_x(p);
        const double f_exp = kpm * (xmd - contact) / (1 + kpm / kw);
        const double f = mean_tail(fw, 500);
        auto &fg = rep.figures();
        fg["contact_force_n"] = f;
        fg["expected_contact_force_n"] = f_exp;
        fg["target_m"] = xmd;
        fg["contact_m"] = contact;
        const double tol = c["contact_force_rel"];
        rep.check(std::fabs(f - f_exp) <= tol * std::fabs(f_exp),
                  strf("contact force %.3f N, set compliance gives %.3f N (within %.0f %%)", f, f_exp, tol * 100));
    }
};

}  // namespace

const Kind &insert_kind()
{
    static const Insert k;
    return k;
}

}  // namespace tandem
