// vibration (thesis Sim I on the testbed): the target steps by
// -scenario.disturbance, which leaves the payload that far from it with the
// arms at rest. Judged: payload and arm errors settle as the designed error
// system (eq. 3-39/3-40) does from the same initial errors.
#include <algorithm>

#include "derive.hpp"
#include "judge.hpp"

namespace tandem {
namespace {

class Vibration : public Kind {
public:
    std::string name() const override { return "vibration"; }
    std::vector<std::string> check_keys() const override { return {"settle_rel", "settle_filter_samples", "noise_band_factor", "residual_rel"}; }
    std::vector<std::string> scenario_keys() const override { return {"disturbance"}; }
    void derive(Derivation &d) const override { derive_disturbance(d); }
    std::unique_ptr<Action> act(Host &host, const Params &p, double) const override
    {
        const double d = p.get("scenario.disturbance");
        host.step(-d);
        host.event("scenario", strf("payload disturbed %g mm from its target", d * 1e3));
        // long enough to see it settle and then what it keeps at rest
        return std::make_unique<Action>(std::max(1.0, 4 * designed_decay_time(p, d, 0.02 * d)));
    }
    void judge(const Record &r, const Checks &c, Report &rep) const override
    {
        judge_settling(r, c, rep, r.size() - (r.action_cycle + 1), true);
    }
};

TANDEM_KIND(Vibration);

}  // namespace
}  // namespace tandem
