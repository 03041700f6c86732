// drop: the squeeze lowered to scenario.f_drop, below the friction limit, on
// purpose. Judged: the payload really slips and falls (truth), and the
// controller's heartbeat reports FAULT with the fault code PAYLOAD_LOST.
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
    std::vector<std::string> check_keys() const override { return {}; }
    bool loses_grasp() const override { return true; }
    double act(Host &host, const Params &p, double) const override
    {
        host.param_write("ctl.f_in", p.get("scenario.f_drop"));
        host.event("scenario", strf("squeeze lowered to %g N, below the friction limit", p.get("scenario.f_drop")));
        return 1.5;
    }
    void judge(const Record &r, const Checks &, Report &rep) const override
    {
        const bool detected = r.fault_cycle >= 0;
        rep.figures()["drop_detected"] = detected;
        rep.figures()["detection_delay_s"] =
            detected && r.drop_cycle >= 0 ? (r.fault_cycle - r.drop_cycle) * kPeriod : NAN;
        rep.check(r.drop_cycle >= 0, "the payload slipped and fell (squeeze below the friction limit)");
        rep.check(detected && r.samples.back().fault == TANDEM_PROTO_HB_CTRL_FAULT_PAYLOAD_LOST_CHOICE,
                  "the controller detected the lost grasp and went to FAULT (PAYLOAD_LOST)");
    }
};

}  // namespace

const Kind &drop_kind()
{
    static const Drop k;
    return k;
}

}  // namespace tandem
