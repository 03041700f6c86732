// drop: the pads' friction falls to scenario.mu_drop (contamination the
// controller is not told of), below what the squeeze needs to carry the
// weight. Judged: the payload really slips and falls (truth), and the
// controller's heartbeat reports the fault PAYLOAD_LOST; holding when it came,
// the controller keeps both axes where they are (SAFE_HOLD).
#include "derive.hpp"
#include "judge.hpp"
#include "timing.hpp"

extern "C" {
#include "tandem_proto.h"
}

namespace tandem {
namespace {

class Drop : public Kind {
public:
    std::string name() const override { return "drop"; }
    std::vector<std::string> scenario_keys() const override { return {"mu_drop"}; }
    std::vector<std::string> check_keys() const override { return {}; }
    bool loses_grasp() const override { return true; }
    std::string rig_refusal() const override
    {
        return "it lowers the pads' friction under the payload, which only a simulated plant can do";
    }
    void derive(Derivation &d) const override
    {
        // the pads' friction falls to half of what the squeeze needs to carry the weight
        const Params &p = d.params();
        d.set("scenario.mu_drop", 0.5 * p.get("plant.payload_mass") * p.get("plant.gravity") / (2 * d.testbed().f_in),
              "half the friction the squeeze needs");
    }
    std::unique_ptr<Action> act(Host &host, const Params &p, double) const override
    {
        host.pad_friction(p.get("scenario.mu_drop"));
        host.event("scenario", strf("the pads' friction falls to mu = %.3g: the squeeze no longer carries the weight",
                                    p.get("scenario.mu_drop")));
        return std::make_unique<Action>(1.5);
    }
    void judge(const Record &r, const Checks &, Report &rep) const override
    {
        const bool detected = r.fault_cycle >= 0;
        rep.figure(fig::drop_detected, detected);
        rep.figure(fig::detection_delay_s, detected && r.drop_cycle >= 0 ? (r.fault_cycle - r.drop_cycle) * kPeriod : NAN);
        rep.check(r.drop_cycle >= 0, "the payload slipped and fell (friction below what the squeeze needs)");
        rep.check(detected && r.samples.back().fault == TANDEM_PROTO_HB_CTRL_FAULT_PAYLOAD_LOST_CHOICE,
                  "the controller detected the lost grasp (fault PAYLOAD_LOST)");
    }
};

TANDEM_KIND(Drop);

}  // namespace
}  // namespace tandem
