// identify: excite the held payload so that a calibration can tell every
// parameter of the axes and the payload apart (tandem_calibrate reads the
// log's bus traffic). All through the host commands a bench would use, each
// checked by the controller's pre-flight before it moves anything, in turn
// for scenario.hold seconds:
//   - the squeeze up to scenario.squeeze_up and back: the springs deflect while the
//     payload stays, which tells the stiffnesses from the masses;
//   - a random telegraph of target steps of scenario.excitation: the arms
//     and the payload accelerate hard (the masses, the viscous coefficients);
//   - moves out and back at four speeds: the rail friction's viscous and
//     Coulomb parts differ by how they grow with speed.
// Judged: the whole excitation ran (every command accepted).
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "derive.hpp"
#include "judge.hpp"
#include "timing.hpp"

extern "C" {
#include "tandem_proto.h"
}

namespace tandem {
namespace {

// one event of the excitation: what, how much, how long to dwell after it
struct Event {
    enum Type { Squeeze, Step, Move } type;
    double value, duration, dwell;
};

// the excitation's n-th event; deterministic (a fixed LFSR), repeating
// every cycle of the three phases
Event event_at(const Params &p, double base, int n)
{
    const double a = std::fabs(p.get("scenario.excitation"));
    const double d = identify_move(p);
    // move durations (s) for d out and back, none faster than
    // scenario.move_fast (0.45 s, or slower where the grasp's reserve needs:
    // derived); the cycle keeps its length, so each speed runs in the hold
    const double fast = p.get("scenario.move_fast");
    const double speeds[] = {std::max(2.0, fast), std::max(1.2, fast), std::max(0.7, fast), std::max(0.45, fast)};
    const int squeezes = 6, steps = 16, moves = 8, period = squeezes + steps + moves + 1;
    const int k = n % period;
    uint32_t lfsr = 0xACE1u + 977u * (uint32_t)n;  // a dwell and a sign per event, from its index
    for (int i = 0; i < 16; ++i) {
        lfsr = (lfsr >> 1) ^ (-(lfsr & 1u) & 0xB400u);
    }
    const double r = (lfsr & 0xFF) / 255.0;
    // base: the set squeeze. It goes up (scenario.squeeze_up, derived) and back,
    // never below the set one: a model not yet calibrated may underrate the
    // payload's weight, and the set squeeze is the one the user gave a margin to.
    if (k < squeezes) {
        return {Event::Squeeze, k % 2 == 0 ? p.get("scenario.squeeze_up") : base, 0, 0.3 + p.get("ctl.squeeze_ramp")};
    }
    if (k == squeezes) {
        return {Event::Squeeze, base, 0, 0.3 + p.get("ctl.squeeze_ramp")};
    }
    if (k < squeezes + 1 + steps) {
        // a telegraph: the target sits at +a/2 or -a/2 and flips
        const int j = k - squeezes - 1;
        return {Event::Step, (j % 2 == 0 ? a : -a) * (j == 0 ? 0.5 : 1.0), 0, 0.15 + 0.3 * r};
    }
    const int j = k - squeezes - 1 - steps;
    const double back = j == moves - 1 ? 0.5 * a : 0;  // the last move returns to the rest point
    return {Event::Move, (j % 2 == 0 ? d : -d) + back, speeds[j / 2], 0.2};
}

class Identify : public Kind {
public:
    std::string name() const override { return "identify"; }
    std::vector<std::string> scenario_keys() const override { return {"excitation", "hold", "move_fast", "squeeze_up"}; }
    std::vector<std::string> check_keys() const override { return {}; }
    double act(Host &host, const Params &p, double) const override
    {
        host.event("scenario", strf("identification: squeeze changes, target steps of %.3g mm, moves of %.3g mm at four "
                                    "speeds (the fastest in %.3g s), for %.3g s", p.get("scenario.excitation") * 1e3,
                                    identify_move(p) * 1e3, p.get("scenario.move_fast"), p.get("scenario.hold")));
        host.memo() = p.get("ctl.f_in");  // the set squeeze (writes change ctl.f_in)
        return p.get("scenario.hold") + 3.0;
    }
    void tick(Host &host, const Params &p) const override
    {
        int &n = host.stage(), &next = host.timer();
        const int now = host.since_action();
        if (now < next || host.mode() != TANDEM_PROTO_HB_CTRL_STATE_HOLD_CHOICE ||
            now * kPeriod > p.get("scenario.hold")) {
            return;
        }
        const Event e = event_at(p, host.memo(), n);
        switch (e.type) {
        case Event::Squeeze:
            host.param_write("ctl.f_in", e.value);
            break;
        case Event::Step:
            host.step(e.value);
            break;
        case Event::Move:
            host.param_write("ctl.move_duration", e.duration);
            host.param_write("ctl.move_transition", 0.25 * e.duration);
            host.move(e.value, false);
            break;
        }
        ++n;
        next = now + (int)std::lround((e.duration + e.dwell) / kPeriod) + 2;
    }
    void judge(const Record &r, const Checks &, Report &rep) const override
    {
        double lo = 1e9, hi = -1e9, vmax = 0;
        for (int k = r.action_cycle; k < r.size(); ++k) {
            lo = std::min(lo, r.samples[k].truth.x_m);
            hi = std::max(hi, r.samples[k].truth.x_m);
            vmax = std::max({vmax, std::fabs(r.samples[k].truth.v[0]), std::fabs(r.samples[k].truth.v[1])});
        }
        rep.figures()["payload_range_m"] = hi - lo;
        rep.figures()["arm_speed_max_m_s"] = vmax;
        rep.check(hi - lo > 0.5 * identify_move(r.p),
                  strf("the excitation ran: the payload moved over %.1f mm, the arms up to %.3f m/s", (hi - lo) * 1e3,
                       vmax));
    }
};

}  // namespace

const Kind &identify_kind()
{
    static const Identify k;
    return k;
}

}  // namespace tandem
