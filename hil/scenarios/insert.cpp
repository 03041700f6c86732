// insert: carry the payload to 2 mm before the fixture wall (a MOVE over
// scenario.duration), then insert slowly (at 10 mm/s: an INSERT over a move
// duration the kind writes first) to a target beyond the wall by what the
// set compliance and the wall's stiffness give for scenario.force:
// press = F (1 / (M K_pmd) + 1 / k_wall). Judged: the contact force at rest is
// K_pm (x_md - contact) / (1 + K_pm / k_wall).
#include <algorithm>
#include <cmath>

#include "derive.hpp"
#include "judge.hpp"
#include "timing.hpp"

extern "C" {
#include "tandem_proto.h"
}

namespace tandem {
namespace {

double contact_x(const Params &p) { return p.get("plant.wall_x") - p.get("plant.payload_width") / 2; }

constexpr double kGap = 0.002, kSpeed = 0.01;  // the slow approach: from 2 mm before the wall at 10 mm/s

double press(const Params &p)
{
    const double kpm = p.get("model.M") * p.get("ctl.kpmd");
    return p.get("scenario.force") * (1 / kpm + 1 / p.get("plant.wall_k"));
}

double slow_duration(const Params &p) { return std::max(0.2, (kGap + press(p)) / kSpeed); }

// the run: the carry to the wall (a MOVE), then, once the controller holds
// again, the slow insertion (an INSERT)
class Inserting : public Action {
public:
    explicit Inserting(double duration_s) : Action(duration_s) {}
    void tick(Host &host, const Params &p) override
    {
        if (stage_ == Stage::Carry && host.mode() == TANDEM_PROTO_HB_CTRL_STATE_MOVE_CHOICE) {
            stage_ = Stage::Carrying;
        } else if (stage_ == Stage::Carrying && host.mode() == TANDEM_PROTO_HB_CTRL_STATE_HOLD_CHOICE) {
            const double d = slow_duration(p);
            host.param_write("ctl.move_duration", d);
            host.param_write("ctl.move_transition", 0.4 * d);
            host.move(kGap + press(p), true);
            host.event("scenario", strf("insert: %.4g mm into the wall in %.3g s, target %.6g m", (kGap + press(p)) * 1e3,
                                        d, contact_x(p) + press(p)));
            stage_ = Stage::Inserting;
        }
    }

private:
    enum class Stage { Carry, Carrying, Inserting } stage_ = Stage::Carry;
};

class Insert : public Kind {
public:
    std::string name() const override { return "insert"; }
    std::string rig_refusal() const override
    {
        return "its wall is the simulated plant's (plant.wall_x, plant.wall_k, plant.payload_width), which a rig's "
               "host cannot know: a real fixture would be driven at where the simulation has it";
    }
    std::vector<std::string> scenario_keys() const override { return {"duration", "transition", "force", "hold"}; }
    std::vector<std::string> check_keys() const override { return {"contact_force_rel"}; }
    void derive(Derivation &d) const override
    {
        derive_force(d, true);
        // the controller presses no harder than a quarter more than the press
        // force (its pre-flight checks the grasp against this)
        Params &p = d.params();
        if (!p.was_set("ctl.press_limit")) {
            const double limit = std::max(1.25 * p.get("scenario.force"), 0.1);
            if (limit < p.get("ctl.press_limit")) {
                p.set_number("ctl.press_limit", std::clamp(limit, p.range("ctl.press_limit").first, 100.0));
                d.note(strf("ctl.press_limit = %.6g: 1.25 times the press force", limit));
            }
        }
    }
    std::unique_ptr<Action> act(Host &host, const Params &p, double rest_x) const override
    {
        host.move(contact_x(p) - kGap - rest_x, false);
        host.event("scenario", strf("insert: to %.6g m, 2 mm before the wall", contact_x(p) - kGap));
        return std::make_unique<Inserting>(p.get("scenario.duration") + slow_duration(p) + 0.1 + p.get("scenario.hold"));
    }
    void judge(const Record &r, const Checks &c, Report &rep) const override
    {
        const Params &p = r.p;
        const int b = r.size();
        const int steady = cycles(kSteadyWindow);
        auto fw = r.slice(b - steady, b, [](const Sample &s, int) { return -s.truth.f_wall; });
        const double kpm = true_M(p) * p.get("ctl.kpmd"), kw = p.get("plant.wall_k");
        const double xmd = r.target.final_x(), contact = contact_x(p);
        const double f_exp = kpm * (xmd - contact) / (1 + kpm / kw);
        const double f = mean_tail(fw, steady);
        rep.figure(fig::contact_force_n, f);
        rep.figure(fig::expected_contact_force_n, f_exp);
        rep.figure(fig::target_m, xmd);
        rep.figure(fig::contact_m, contact);
        const double tol = c["contact_force_rel"];
        rep.check(std::fabs(f - f_exp) <= tol * std::fabs(f_exp),
                  strf("contact force %.3f N, set compliance gives %.3f N (within %.0f %%)", f, f_exp, tol * 100));
    }
};

TANDEM_KIND(Insert);

}  // namespace
}  // namespace tandem
