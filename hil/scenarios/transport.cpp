// transport (thesis Sim II on the testbed): carry the payload
// scenario.distance in scenario.duration with blends of scenario.transition
// (eq. 3-42). Judged: tracking of the commanded target, the squeeze.
#include <algorithm>
#include <cmath>

#include "derive.hpp"
#include "judge.hpp"
#include "timing.hpp"

namespace tandem {
namespace {

class Transport : public Kind {
public:
    std::string name() const override { return "transport"; }
    std::vector<std::string> check_keys() const override { return {"max_tracking_error_m", "internal_force_rel"}; }
    std::vector<std::string> scenario_keys() const override { return {"distance", "duration", "transition"}; }
    void derive(Derivation &d) const override
    {
        derive_distance(d);
        refuse_coarse_placement(d);
    }
    std::unique_ptr<Action> act(Host &host, const Params &p, double) const override
    {
        host.move(p.get("scenario.distance"), false);
        host.event("scenario", strf("move %g m in %g s, transitions %g s", p.get("scenario.distance"),
                                    p.get("scenario.duration"), p.get("scenario.transition")));
        return std::make_unique<Action>(p.get("scenario.duration") + (kTrackingAfterMove + 0.1));
    }
    void judge(const Record &r, const Checks &c, Report &rep) const override
    {
        judge_tracking(r, c, rep, r.action_cycle + 1, "");
    }
    // on a rig: the payload sensor against the commanded target over the move and half a second after it
    // (the sensor's noise included), the squeeze by the deflections on the model's stiffnesses
    void judge_on_rig(const Record &r, const Checks &c, Report &rep) const override
    {
        const Testbed t(r.p);
        const int a = r.action_cycle + 1;
        const int end = std::min(r.size(), tracking_end(r));
        const double share = allocation(r.p).ff;
        double mx = 0, dev = 0;
        for (int k = a; k < end; ++k) {
            const Sample &s = r.samples[k];
            mx = std::max(mx, std::fabs(r.target.at(k).x - s.sensed_xm));
            const double f_in = (1 - share) * t.k[0] * s.sensed_defl[0] - share * t.k[1] * s.sensed_defl[1];
            dev = std::max(dev, std::fabs(f_in - t.f_in));
        }
        rep.figure(fig::max_tracking_error_m, mx);
        rep.figure(fig::internal_force_max_dev_n, dev);
        const double tol = c["max_tracking_error_m"], rel = c["internal_force_rel"];
        rep.check(mx <= tol, strf("max tracking error %.1f um by the payload sensor (<= %.0f um)", mx * 1e6, tol * 1e6));
        rep.check(dev <= rel * t.f_in, strf("internal force deviation %.3f N by the deflections (<= %.0f %% of %.1f N)",
                                            dev, 100 * rel, t.f_in));
    }
};

TANDEM_KIND(Transport);

}  // namespace
}  // namespace tandem
