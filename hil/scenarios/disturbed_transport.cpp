// disturbed-transport (thesis Sim III on the testbed): the vibration
// disturbance and the transport move at once. Judged: the payload settles as
// the designed error system (the arms reported), then tracks; the squeeze.
#include <algorithm>
#include <cmath>

#include "derive.hpp"
#include "judge.hpp"
#include "timing.hpp"

namespace tandem {
namespace {

class DisturbedTransport : public Kind {
public:
    std::string name() const override { return "disturbed-transport"; }
    std::vector<std::string> scenario_keys() const override { return {"distance", "disturbance", "duration", "transition"}; }
    std::vector<std::string> check_keys() const override
    {
        return {"settle_rel", "settle_filter_samples", "noise_band_factor", "residual_rel", "settle_window_s", "tracking_from_s", "max_tracking_error_m",
                "internal_force_rel"};
    }
    void derive(Derivation &d) const override
    {
        derive_distance(d);
        derive_disturbance(d);
        refuse_coarse_placement(d);
        // the disturbance must have died out (under a quarter of the tracking
        // tolerance, by the designed error system) within the first half of
        // the move, or the tracking has nothing left to judge
        const Params &p = d.params();
        const double tol = 0.25 * d.check("max_tracking_error_m"), half = 0.5 * p.get("scenario.duration");
        const double dist = std::fabs(p.get("scenario.disturbance"));
        const double t_decay = designed_decay_time(p, dist, tol);
        if (t_decay > half) {
            d.refuse(strf("the payload's designed poles take %.2f s to bring the %.3g mm disturbance under %.0f um, "
                          "more than half the %.2f s move", t_decay, dist * 1e3, tol * 1e6, 2 * half));
        }
    }
    std::unique_ptr<Action> act(Host &host, const Params &p, double) const override
    {
        host.step(-p.get("scenario.disturbance"));
        host.move(p.get("scenario.distance"), false);
        host.event("scenario", strf("move %g m in %g s, transitions %g s", p.get("scenario.distance"),
                                    p.get("scenario.duration"), p.get("scenario.transition")));
        return std::make_unique<Action>(p.get("scenario.duration") + (kTrackingAfterMove + 0.1));
    }
    void judge(const Record &r, const Checks &c, Report &rep) const override
    {
        // the payload's own poles set when the disturbance has died out: the
        // settling is read over three times the designed settling time at
        // least, the tracking judged once the designed error system has
        // brought the disturbance under a quarter of the tolerance
        const Params &p = r.p;
        const double d = std::fabs(p.get("scenario.disturbance"));
        const double window = std::max(c["settle_window_s"], 3 * designed_decay_time(p, d, 0.02 * d));
        const double from_s = std::max(c["tracking_from_s"], designed_decay_time(p, d, 0.25 * c["max_tracking_error_m"]));
        rep.figure(fig::tracking_from_s, from_s);
        judge_settling(r, c, rep, cycles(window), false);
        const int from = r.action_cycle + 1 + cycles(from_s);
        judge_tracking(r, c, rep, from, strf(" from %.2f s, when the disturbance has died out", from_s).c_str());
    }
};

TANDEM_KIND(DisturbedTransport);

}  // namespace
}  // namespace tandem
