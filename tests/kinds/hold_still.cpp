// hold-still: a scenario kind that is not part of Tandem, kept in a folder of
// its own to show (tests/py/test_kinds.py, which writes its .scn) that a kind
// is one .cpp and one .scn: the payload held for scenario.hold, its squeeze
// written 10 % up halfway (a stage of the kind's own run state). Judged: the
// payload creeps by no more than creep_m.
#include <cmath>

#include "judge.hpp"
#include "timing.hpp"

extern "C" {
#include "tandem_proto.h"
}

namespace tandem {
namespace {

class Holding : public Action {
public:
    Holding(double duration_s, double f_in) : Action(duration_s), f_in_(f_in) {}
    void tick(Host &host, const Params &) override
    {
        if (!raised_ && host.since_action() >= cycles(0.5 * duration_s()) &&
            host.mode() == TANDEM_PROTO_HB_CTRL_STATE_HOLD_CHOICE) {
            host.param_write("ctl.f_in", 1.1 * f_in_);
            host.event("scenario", "squeeze 10 % up");
            raised_ = true;
        }
    }

private:
    const double f_in_;
    bool raised_ = false;
};

class HoldStill : public Kind {
public:
    std::string name() const override { return "hold-still"; }
    std::vector<std::string> check_keys() const override { return {"creep_m"}; }
    std::vector<std::string> scenario_keys() const override { return {"hold"}; }
    std::unique_ptr<Action> act(Host &host, const Params &p, double) const override
    {
        host.event("scenario", "hold still");
        return std::make_unique<Holding>(p.get("scenario.hold"), p.get("ctl.f_in"));
    }
    void judge(const Record &r, const Checks &c, Report &rep) const override
    {
        const double creep = r.samples.back().truth.z_m - r.samples[r.action_cycle + 1].truth.z_m;
        rep.figure(fig::payload_creep_m, creep);
        rep.check(std::fabs(creep) <= c["creep_m"], strf("payload creep %.2e m (<= %.0e m)", creep, c["creep_m"]));
    }
};

TANDEM_KIND(HoldStill);

}  // namespace
}  // namespace tandem
