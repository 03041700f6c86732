#include "derive.hpp"

#include <algorithm>
#include <cmath>

#include "judge.hpp"
#include "report.hpp"

namespace tandem {

namespace {

struct Testbed {
    double M, K_pm, f_in, margin, k[2], sh_ff[2], sh_fb[2], defl_limit, noise_defl, noise_pos, resolution = 0;
    double gain_ff = 1;  // the pre-flight's overshoot factor on the payload's inertial force
    double W[2], b[2], fc[2];  // each arm's mass, viscous and Coulomb friction (model.*)
    double force_room;         // the drives' force: the current limit less the headroom kept

    explicit Testbed(const Params &p)
        : M(p.get("model.M")), K_pm(p.get("model.M") * p.get("ctl.kpmd")), f_in(p.get("ctl.f_in")),
          margin(p.get("ctl.grasp_margin")), k{p.get("model.k1"), p.get("model.k2")},
          defl_limit(std::min(p.get("ctl.fault_defl"), p.get("model.spring_travel")) - p.get("ctl.defl_margin")),
          noise_defl(std::max(p.get("plant.defl_noise") * p.get("plant.noise"), p.get("plant.defl_res"))),
          noise_pos(std::max(p.get("plant.pos_noise") * p.get("plant.noise"), p.get("plant.pos_res"))),
          W{p.get("model.W1"), p.get("model.W2")}, b{p.get("model.viscous1"), p.get("model.viscous2")},
          fc{p.get("model.coulomb1"), p.get("model.coulomb2")},
          force_room(p.get("ctl.current_headroom") * p.get("model.current_limit") * p.get("model.force_per_amp"))
    {
        // the payload is placed through the arms: an arm's position, read to
        // an encoder count, moves the spring force by k_i counts, which the
        // payload servo turns into k_i count / (M K_pmd) of payload error. It
        // joins the position noise floor.
        resolution = p.get("model.enc_m_per_count") * std::max(k[0], k[1]) / K_pm;
        noise_pos = std::max(noise_pos, resolution);
        const Shares s = allocation(p);
        sh_fb[0] = std::fabs(s.fb);
        sh_fb[1] = std::fabs(1 - s.fb);
        const CheckPicture c = check_picture(p);
        sh_ff[0] = std::fabs(c.share);
        sh_ff[1] = std::fabs(1 - c.share);
        gain_ff = c.gain;
    }
    // the largest force along the rail the grasp can take on its feedback
    // share with half of its reserve left: each pad keeps pushing by twice the
    // margin, each spring stays inside half of its deflection headroom
    double force_reserve() const
    {
        double f = 1e9;
        for (int i = 0; i < 2; ++i) {
            if (sh_fb[i] > 1e-9) {
                f = std::min(f, 0.5 * (f_in - 2 * margin) / sh_fb[i]);
                f = std::min(f, 0.5 * (defl_limit * k[i] - f_in) / sh_fb[i]);
            }
        }
        return std::max(f, 0.0);
    }
    // the largest acceleration of the held payload with half of the grasp's
    // reserve left, as the controller's pre-flight counts it for ctl.law: each
    // pad takes its share of gain M a, keeps pushing by the margin, its spring
    // inside the deflection limit, its drive (W a + pad force + b v + f_c)
    // inside the force the current headroom gives (v: up to v_max)
    double accel_reserve(double v_max) const
    {
        double a = 1e9;
        for (int i = 0; i < 2; ++i) {
            const double m = gain_ff * sh_ff[i] * M;  // the pad's force per unit of acceleration
            if (m > 1e-9) {
                a = std::min(a, 0.5 * (f_in - margin) / m);
                a = std::min(a, 0.5 * (defl_limit * k[i] - f_in) / m);
            }
            a = std::min(a, 0.5 * (force_room - f_in - fc[i] - b[i] * v_max) / (W[i] + m));
        }
        return std::max(a, 0.0);
    }
};

}  // namespace

double identify_move(const Params &p)
{
    return std::min(0.04, 0.25 * std::min(p.get("ctl.travel_max"), -p.get("ctl.travel_min")));
}

Derived derive_scenario(Params &p, const std::string &kind, const std::map<std::string, double> &checks)
{
    Derived res;
    std::vector<std::string> &out = res.lines;
    const Testbed t(p);
    auto set = [&](const std::string &name, double v, const std::string &why) {
        if (p.get(name) == 0) {
            const auto r = p.range(name);
            p.set_number(name, std::clamp(v, r.first, r.second));  // a derived value stays in the schema
            out.push_back(strf("%s = %.6g: %s", name.c_str(), p.get(name), why.c_str()));
        }
    };
    // the transport: 0.1 m, or what the travel allows
    set("scenario.distance", std::min(0.1, 0.8 * p.get("ctl.travel_max")), "0.1 m, inside the travel");
    // step force and press force: 2 N where the grasp's reserve allows, and
    // never more than 80 % of the press limit an insertion is clamped at
    const bool force_derived = p.get("scenario.force") == 0;
    set("scenario.force", std::min({2.0, t.force_reserve(), 0.8 * p.get("ctl.press_limit")}),
        "2 N, or what the grasp's reserve allows");
    // a force is judged by the displacement F / (M K_pmd) it makes: 20 times the position noise floor
    const double f_needed = 20 * t.noise_pos * t.K_pm;
    if (force_derived && (kind == "step-force" || kind == "insert") && p.get("scenario.force") < f_needed) {
        res.refusal = strf("the grasp's reserve allows a force of %.3g N along the rail; the %.3g mm it would "
                           "displace the payload by is not 20 times the position sensor's noise floor (%.3g N needed)",
                           p.get("scenario.force"), p.get("scenario.force") / t.K_pm * 1e3, f_needed);
    }
    // insertion: the controller presses no harder than a quarter more than
    // the press force (its pre-flight checks the grasp against this)
    if (!p.was_set("ctl.press_limit")) {
        const double limit = std::max(1.25 * p.get("scenario.force"), 0.1);
        if (limit < p.get("ctl.press_limit")) {
            p.set_number("ctl.press_limit", std::clamp(limit, p.range("ctl.press_limit").first, 100.0));
            out.push_back(strf("ctl.press_limit = %.6g: 1.25 times the press force", limit));
        }
    }
    // identify: the squeeze goes up by a quarter, or by what half of the
    // springs' and the currents' headroom allows (never below the set one)
    double up = std::min(1.25 * t.f_in, p.range("ctl.f_in").second);
    for (int i = 0; i < 2; ++i) {
        up = std::min({up, t.f_in + 0.5 * (t.defl_limit * t.k[i] - t.f_in),
                       t.f_in + 0.5 * (t.force_room - t.fc[i] - t.f_in)});
    }
    set("scenario.squeeze_up", std::max(up, t.f_in), "1.25 ctl.f_in, or what the springs' and currents' headroom allows");
    // vibration: the arms' initial errors (their share of K_pm d over k_i)
    // must stand 20 times above the deflection sensor's noise floor, the
    // payload's 20 times above the position sensor's, so that the settling
    // bands stay well below the errors; the payload at least 1 mm off; the
    // springs inside half of their headroom and the step of the hand targets
    // (K_pi share K_pm d / k_i) inside half of the current headroom
    double needed = 20 * t.noise_pos;
    double cap = 0.2 * p.get("ctl.travel_max");
    for (int i = 0; i < 2; ++i) {
        if (t.sh_fb[i] > 1e-9) {
            const double kp = std::fabs(t.W[i] * p.get(i == 0 ? "ctl.kp1d" : "ctl.kp2d") - t.k[i]);
            needed = std::max(needed, 20 * t.noise_defl * t.k[i] / (t.sh_fb[i] * t.K_pm));
            cap = std::min(cap, 0.5 * (t.defl_limit * t.k[i] - t.f_in) / (t.sh_fb[i] * t.K_pm));
            cap = std::min(cap, 0.5 * (t.force_room - t.f_in - t.fc[i]) * t.k[i] / (kp * t.sh_fb[i] * t.K_pm));
        }
    }
    cap = std::min(cap, p.range("scenario.disturbance").second);
    const bool d_derived = p.get("scenario.disturbance") == 0;
    set("scenario.disturbance", std::max(std::min(std::max(needed, 1e-3), cap), 1e-5),
        "1 mm, or more for errors 20x the sensors' noise floor, inside the springs' and the currents' headroom");
    // identify: steps as large as that headroom allows (the fit's precision
    // grows with the excitation against the sensors' noise), at most 5 mm
    set("scenario.excitation", std::max(std::min(cap, 5e-3), 1e-5),
        "what half of the springs' and currents' headroom allows, at most 5 mm");
    // identify: its fastest move (identify_move(p) out, then back, each in
    // scenario.move_fast with blends of a quarter of it: a peak acceleration of
    // d / (0.75 * 0.125 T^2), ctl_traj.h) inside half of the grasp's reserve.
    // The speed is bounded by the 0.45 s one's (conservative: slower is less).
    // Slower than 1.2 s, the moves no longer come at two speeds or more (the
    // others are 2 s and 1.2 s), and the friction's viscous and Coulomb parts
    // need them: refused.
    {
        const double d = identify_move(p), fastest = 0.45, slowest_fast = 1.2;
        const double a = t.accel_reserve(d / (0.75 * fastest));
        const bool derived = p.get("scenario.move_fast") == 0;
        const double need = a > 0 ? std::sqrt(d / (0.75 * 0.125 * a)) : INFINITY;
        if (derived && kind == "identify" && !(a > 0)) {
            res.refusal = "half of the grasp's reserve leaves nothing for the payload's inertia: identify cannot move it";
        } else if (derived && kind == "identify" && need > slowest_fast) {
            res.refusal = strf("half of the grasp's reserve takes the payload's inertia on %.3g mm moves no faster "
                               "than in %.3g s; identify needs moves at two speeds or more, the fastest within %.3g s "
                               "(the friction's viscous and Coulomb parts)", d * 1e3, need, slowest_fast);
        }
        set("scenario.move_fast", std::clamp(need, fastest, slowest_fast),
            "0.45 s, or as slow as half of the grasp's reserve for the payload's inertia needs");
    }
    if (d_derived && (kind == "vibration" || kind == "disturbed-transport") && cap < needed) {
        res.refusal = strf("the springs' and currents' headroom allows a disturbance of %.3g mm; the errors it "
                           "makes would not stand 20 times above the sensors' noise floor (%.3g mm needed)",
                           cap * 1e3, needed * 1e3);
    }
    // transports: the payload's resolution through the arms (above) inside
    // half of the tracking tolerance
    if ((kind == "transport" || kind == "disturbed-transport") && res.refusal.empty() &&
        t.resolution > 0.5 * checks.at("max_tracking_error_m")) {
        res.refusal = strf("an arm's encoder count through the stiffer spring (%.0f N/m) against the payload servo "
                           "(M K_pmd = %.0f N/m) places the payload to %.0f um only, more than half the %.0f um tolerance",
                           std::max(t.k[0], t.k[1]), t.K_pm, t.resolution * 1e6, checks.at("max_tracking_error_m") * 1e6);
    }
    // disturbed transport: the disturbance must have died out (under a
    // quarter of the tracking tolerance, by the designed error system) within
    // the first half of the move, or the tracking has nothing left to judge
    if (kind == "disturbed-transport" && res.refusal.empty()) {
        const double tol = 0.25 * checks.at("max_tracking_error_m"), half = 0.5 * p.get("scenario.duration");
        const double t_decay = designed_decay_time(p, std::fabs(p.get("scenario.disturbance")), tol);
        if (t_decay > half) {
            res.refusal = strf("the payload's designed poles take %.2f s to bring the %.3g mm disturbance under %.0f um, "
                               "more than half the %.2f s move", t_decay, std::fabs(p.get("scenario.disturbance")) * 1e3,
                               tol * 1e6, 2 * half);
        }
    }
    // drop: the pads' friction falls to half of what the squeeze needs to carry the weight
    set("scenario.mu_drop", 0.5 * p.get("plant.payload_mass") * p.get("plant.gravity") / (2 * t.f_in),
        "half the friction the squeeze needs");
    // a bump: enough to drive the softer spring 1.5x past the fault limit in the pulse
    const double k_soft = std::min(t.k[0], t.k[1]);
    set("fault.push_force", 1.5 * (p.get("ctl.fault_defl") * k_soft + t.f_in) / std::max(t.sh_fb[0], t.sh_fb[1]),
        "drives a spring past ctl.fault_defl");
    return res;
}

}  // namespace tandem
