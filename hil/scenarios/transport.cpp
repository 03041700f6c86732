// transport (thesis Sim II on the testbed): carry the payload
// scenario.distance in scenario.duration with blends of scenario.transition
// (eq. 3-42). Judged: tracking of the commanded target, the squeeze.
#include "derive.hpp"
#include "judge.hpp"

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
};

TANDEM_KIND(Transport);

}  // namespace
}  // namespace tandem
