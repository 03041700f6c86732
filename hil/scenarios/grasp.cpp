// grasp: hold the payload on friction alone for a second.
// Judged: the squeeze the springs hold stays within internal_force_rel of
// ctl.f_in; the payload creeps down by no more than creep_m.
#include <cmath>

#include "judge.hpp"
#include "timing.hpp"

namespace tandem {
namespace {

class Grasp : public Kind {
public:
    std::string name() const override { return "grasp"; }
    std::vector<std::string> check_keys() const override { return {"internal_force_rel", "creep_m"}; }
    std::vector<std::string> scenario_keys() const override { return {}; }
    std::unique_ptr<Action> act(Host &host, const Params &, double) const override
    {
        host.event("scenario", "hold the grasp");
        return std::make_unique<Action>(1.0);
    }
    void judge(const Record &r, const Checks &c, Report &rep) const override
    {
        const int a = r.action_cycle + 1, b = r.size();
        const double f_in = r.p.get("ctl.f_in");
        auto fin = r.slice(a, b, [&](const Sample &s, int) { return internal_force(r.p, s); });
        double dev = 0;
        for (double x : fin) {
            dev = std::max(dev, std::fabs(x - f_in));
        }
        const double creep = r.samples[b - 1].truth.z_m - r.samples[a].truth.z_m;
        rep.figure(fig::internal_force_n, mean_tail(fin, cycles(0.2)));
        rep.figure(fig::internal_force_max_dev_n, dev);
        rep.figure(fig::payload_creep_m, creep);
        const double rel = c["internal_force_rel"];
        rep.check(dev <= rel * f_in, strf("internal force %.3f N (target %.3f N), max deviation %.3f N <= %.0f %%",
                                          mean_tail(fin, cycles(0.2)), f_in, dev, 100 * rel));
        rep.check(std::fabs(creep) <= c["creep_m"],
                  strf("payload creep %.2e m over the hold (<= %.0e m)", creep, c["creep_m"]));
    }
};

TANDEM_KIND(Grasp);

}  // namespace
}  // namespace tandem
