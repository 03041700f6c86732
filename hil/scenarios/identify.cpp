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

// the run: one event of the excitation after the other, each once the
// controller holds again and the last one's move and dwell are over
class Exciting : public Action {
public:
    Exciting(double duration_s, double base_squeeze) : Action(duration_s), base_(base_squeeze) {}
    void tick(Host &host, const Params &p) override
    {
        const int now = host.since_action();
        if (now < next_ || host.mode() != TANDEM_PROTO_HB_CTRL_STATE_HOLD_CHOICE || now * kPeriod > p.get("scenario.hold")) {
            return;
        }
        const Event e = event_at(p, base_, n_);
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
        ++n_;
        next_ = now + cycles(e.duration + e.dwell) + 2;
    }

private:
    const double base_;  // the set squeeze (the writes change ctl.f_in)
    int n_ = 0;          // the next event's index
    int next_ = 0;       // when it may come (cycles since the action)
};

class Identify : public Kind {
public:
    std::string name() const override { return "identify"; }
    std::vector<std::string> scenario_keys() const override { return {"excitation", "hold", "move_fast", "squeeze_up"}; }
    std::vector<std::string> check_keys() const override { return {}; }
    void derive(Derivation &d) const override
    {
        Params &p = d.params();
        const Testbed &t = d.testbed();
        // the squeeze goes up by a quarter, or by what half of the springs'
        // and the currents' headroom allows (never below the set one)
        double up = std::min(1.25 * t.f_in, p.range("ctl.f_in").second);
        for (int i = 0; i < 2; ++i) {
            up = std::min({up, t.f_in + 0.5 * (t.defl_limit * t.k[i] - t.f_in),
                           t.f_in + 0.5 * (t.force_room - t.fc[i] - t.f_in)});
        }
        d.set("scenario.squeeze_up", std::max(up, t.f_in),
              "1.25 ctl.f_in, or what the springs' and currents' headroom allows");
        // steps as large as that headroom allows (the fit's precision grows
        // with the excitation against the sensors' noise), at most 5 mm
        double needed, cap;
        t.disturbance_bounds(p, &needed, &cap);
        d.set("scenario.excitation", std::max(std::min(cap, 5e-3), 1e-5),
              "what half of the springs' and currents' headroom allows, at most 5 mm");
        // its fastest move (identify_move(p) out, then back, each in
        // scenario.move_fast with blends of a quarter of it: a peak acceleration of
        // d / (0.75 * 0.125 T^2), ctl_traj.h) inside half of the grasp's reserve.
        // The speed is bounded by the 0.45 s one's (conservative: slower is less).
        // Slower than 1.2 s, the moves no longer come at two speeds or more (the
        // others are 2 s and 1.2 s), and the friction's viscous and Coulomb parts
        // need them: refused.
        const double dist = identify_move(p), fastest = 0.45, slowest_fast = 1.2;
        const double a = t.accel_reserve(dist / (0.75 * fastest));
        const bool derived = d.open("scenario.move_fast");
        const double need = a > 0 ? std::sqrt(dist / (0.75 * 0.125 * a)) : INFINITY;
        if (derived && !(a > 0)) {
            d.refuse("half of the grasp's reserve leaves nothing for the payload's inertia: identify cannot move it");
        } else if (derived && need > slowest_fast) {
            d.refuse(strf("half of the grasp's reserve takes the payload's inertia on %.3g mm moves no faster "
                          "than in %.3g s; identify needs moves at two speeds or more, the fastest within %.3g s "
                          "(the friction's viscous and Coulomb parts)", dist * 1e3, need, slowest_fast));
        }
        d.set("scenario.move_fast", std::clamp(need, fastest, slowest_fast),
              "0.45 s, or as slow as half of the grasp's reserve for the payload's inertia needs");
    }
    std::unique_ptr<Action> act(Host &host, const Params &p, double) const override
    {
        host.event("scenario", strf("identification: squeeze changes, target steps of %.3g mm, moves of %.3g mm at four "
                                    "speeds (the fastest in %.3g s), for %.3g s", p.get("scenario.excitation") * 1e3,
                                    identify_move(p) * 1e3, p.get("scenario.move_fast"), p.get("scenario.hold")));
        return std::make_unique<Exciting>(p.get("scenario.hold") + 3.0, p.get("ctl.f_in"));
    }
    void judge(const Record &r, const Checks &, Report &rep) const override
    {
        double lo = 1e9, hi = -1e9, vmax = 0;
        for (int k = r.action_cycle; k < r.size(); ++k) {
            lo = std::min(lo, r.samples[k].truth.x_m);
            hi = std::max(hi, r.samples[k].truth.x_m);
            vmax = std::max({vmax, std::fabs(r.samples[k].truth.v[0]), std::fabs(r.samples[k].truth.v[1])});
        }
        rep.figure(fig::payload_range_m, hi - lo);
        rep.figure(fig::arm_speed_max_m_s, vmax);
        rep.check(hi - lo > 0.5 * identify_move(r.p),
                  strf("the excitation ran: the payload moved over %.1f mm, the arms up to %.3f m/s", (hi - lo) * 1e3,
                       vmax));
    }
};

TANDEM_KIND(Identify);

}  // namespace
}  // namespace tandem
