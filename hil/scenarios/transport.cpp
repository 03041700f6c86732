// transport (thesis Sim II on the testbed): carry the payload
// scenario.distance in scenario.duration with blends of scenario.transition
// (eq. 3-42). Judged: tracking of the commanded target, the squeeze.
#include "judge.hpp"

namespace tandem {
namespace {

class Transport : public Kind {
public:
    std::string name() const override { return "transport"; }
    std::vector<std::string> check_keys() const override { return {"max_tracking_error_m", "internal_force_rel"}; }
    std::vector<std::string> scenario_keys() const override { return {"distance", "duration", "transition"}; }
    double act(Host &host, const Params &p, double) const override
    {
        host.move(p.get("scenario.distance"), false);
        host.event("scenario", strf("move %g m in %g s, transitions %g s", p.get("scenario.distance"),
                                    p.get("scenario.duration"), p.get("scenario.transition")));
        return p.get("scenario.duration") + 0.6;
    }
    void judge(const Record &r, const Checks &c, Report &rep) const override
    {
        judge_tracking(r, c, rep, r.action_cycle + 1, "");
    }
};

}  // namespace

const Kind &transport_kind()
{
    static const Transport k;
    return k;
}

}  // namespace tandem
