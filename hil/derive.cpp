#include "derive.hpp"

#include <algorithm>
#include <cmath>

#include "judge.hpp"
#include "report.hpp"
#include "scenario.hpp"
#include "timing.hpp"

extern "C" {
#include "ctl_preflight.h"
}

namespace tandem {

ctl_ctrl_config_t controller_config(const Params &p)
{
    ctl_params_t cp{};
    for (const auto &name : p.names()) {
        const int32_t i = ctl_param_find(name.c_str());
        if (i >= 0) {
            cp.v[i] = p.get(name);
        }
    }
    ctl_ctrl_config_t cfg{};
    ctl_ctrl_configure(&cp, kPeriod, &cfg);
    return cfg;
}

Testbed::Testbed(const Params &p)
    : cfg(controller_config(p)), M(cfg.coop.M), K_pm(cfg.coop.M * cfg.coop.kpmd), f_in(cfg.f_in),
      margin(cfg.grasp_margin), k{cfg.coop.k[0], cfg.coop.k[1]}, defl_limit(cfg.defl_limit),
      noise_defl(std::max(p.get("plant.defl_noise") * p.get("plant.noise"), p.get("plant.defl_res"))),
      noise_pos(std::max(p.get("plant.pos_noise") * p.get("plant.noise"), p.get("plant.pos_res"))),
      W{cfg.coop.W[0], cfg.coop.W[1]}, fc{cfg.coop.fc[0], cfg.coop.fc[1]},
      force_room(cfg.current_plan * cfg.force_per_amp)
{
    // the payload is placed through the arms: an arm's position, read to
    // an encoder count, moves the spring force by k_i counts, which the
    // payload servo turns into k_i count / (M K_pmd) of payload error. It
    // joins the position noise floor.
    resolution = cfg.m_per_count * std::max(k[0], k[1]) / K_pm;
    noise_pos = std::max(noise_pos, resolution);
    const Shares s = allocation(p);
    sh_fb[0] = std::fabs(s.fb);
    sh_fb[1] = std::fabs(1 - s.fb);
}

double Testbed::force_reserve() const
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

double Testbed::accel_reserve(double v_max) const { return 0.5 * ctl_accel_room(&cfg, f_in, v_max); }

void Testbed::disturbance_bounds(const Params &p, double *needed_out, double *cap_out) const
{
    // the arms' initial errors (their share of K_pm d over k_i) must stand 20
    // times above the deflection sensor's noise floor, the payload's 20 times
    // above the position sensor's, so that the settling bands stay well below
    // the errors; the springs inside half of their headroom and the step of
    // the hand targets (K_pi share K_pm d / k_i) inside half of the current
    // headroom
    double needed = 20 * noise_pos;
    double cap = 0.2 * p.get("ctl.travel_max");
    for (int i = 0; i < 2; ++i) {
        if (sh_fb[i] > 1e-9) {
            const double kp = std::fabs(W[i] * p.get(i == 0 ? "ctl.kp1d" : "ctl.kp2d") - k[i]);
            needed = std::max(needed, 20 * noise_defl * k[i] / (sh_fb[i] * K_pm));
            cap = std::min(cap, 0.5 * (defl_limit * k[i] - f_in) / (sh_fb[i] * K_pm));
            cap = std::min(cap, 0.5 * (force_room - f_in - fc[i]) * k[i] / (kp * sh_fb[i] * K_pm));
        }
    }
    *needed_out = needed;
    *cap_out = std::min(cap, p.range("scenario.disturbance").second);
}

Derivation::Derivation(Params &p, const std::map<std::string, double> &checks) : p_(p), checks_(checks), t_(p) {}

void Derivation::set(const std::string &name, double v, const std::string &why)
{
    if (open(name)) {
        const auto r = p_.range(name);
        p_.set_number(name, std::clamp(v, r.first, r.second));  // a derived value stays in the schema
        lines_.push_back(strf("%s = %.6g: %s", name.c_str(), p_.get(name), why.c_str()));
    }
}

void Derivation::refuse(const std::string &why)
{
    if (refusal_.empty()) {
        refusal_ = why;
    }
}

double identify_move(const Params &p)
{
    return std::min(0.04, 0.25 * std::min(p.get("ctl.travel_max"), -p.get("ctl.travel_min")));
}

void derive_distance(Derivation &d)
{
    d.set("scenario.distance", std::min(0.1, 0.8 * d.params().get("ctl.travel_max")), "0.1 m, inside the travel");
}

void derive_force(Derivation &d, bool judged)
{
    const Params &p = d.params();
    const Testbed &t = d.testbed();
    const bool derived = d.open("scenario.force");
    d.set("scenario.force", std::min({2.0, t.force_reserve(), 0.8 * p.get("ctl.press_limit")}),
          "2 N, or what the grasp's reserve allows");
    // a force is judged by the displacement F / (M K_pmd) it makes: 20 times the position noise floor
    const double f_needed = 20 * t.noise_pos * t.K_pm;
    // derived or set: a force too small to measure cannot be judged either way (a set 1e-9 N once FAILED)
    if (judged && std::fabs(p.get("scenario.force")) < f_needed) {
        d.refuse(strf("%s a force of %.3g N along the rail; the %.3g mm it would displace the payload by is not "
                      "20 times the position sensor's noise floor (%.3g N needed)",
                      derived ? "the grasp's reserve allows" : "scenario.force sets", p.get("scenario.force"),
                      std::fabs(p.get("scenario.force")) / t.K_pm * 1e3, f_needed));
    }
}

void derive_disturbance(Derivation &d)
{
    double needed, cap;
    d.testbed().disturbance_bounds(d.params(), &needed, &cap);
    const bool derived = d.open("scenario.disturbance");
    d.set("scenario.disturbance", std::max(std::min(std::max(needed, 1e-3), cap), 1e-5),
          "1 mm, or more for errors 20x the sensors' noise floor, inside the springs' and the currents' headroom");
    if (derived && cap < needed) {
        d.refuse(strf("the springs' and currents' headroom allows a disturbance of %.3g mm; the errors it "
                      "makes would not stand 20 times above the sensors' noise floor (%.3g mm needed)",
                      cap * 1e3, needed * 1e3));
    }
}

void refuse_coarse_placement(Derivation &d)
{
    const Testbed &t = d.testbed();
    const double tol = d.check("max_tracking_error_m");
    if (t.resolution > 0.5 * tol) {
        d.refuse(strf("an arm's encoder count through the stiffer spring (%.0f N/m) against the payload servo "
                      "(M K_pmd = %.0f N/m) places the payload to %.0f um only, more than half the %.0f um tolerance",
                      std::max(t.k[0], t.k[1]), t.K_pm, t.resolution * 1e6, tol * 1e6));
    }
}

Derived derive_scenario(Params &p, const Kind &kind, const std::map<std::string, double> &checks)
{
    Derivation d(p, checks);
    kind.derive(d);
    // every kind: a bump the fault injector gives drives the softer spring 1.5x past the fault limit in the pulse
    const Testbed &t = d.testbed();
    const double k_soft = std::min(t.k[0], t.k[1]);
    const bool derived = d.open("fault.push_force");
    d.set("fault.push_force", 1.5 * (p.get("ctl.fault_defl") * k_soft + t.f_in) / std::max(t.sh_fb[0], t.sh_fb[1]),
          "drives a spring past ctl.fault_defl");
    // the pulse reaches the arm behind the payload through its spring: with the squeeze on top it must stay
    // inside what that arm's drive gives at its current limit and its rail friction holds, or the arm is
    // pushed back and the payload with it, whatever a controller does (a deflection fault's SAFE_HOLD keeps
    // the axes where they are: it cannot hold more than the drives do)
    const double hold = std::min(t.cfg.current_limit * t.cfg.force_per_amp + t.fc[0],
                                 t.cfg.current_limit * t.cfg.force_per_amp + t.fc[1]);
    const double push = std::fabs(p.get("fault.push_force"));
    if (p.get("fault.push_at") >= 0 && push + t.f_in > hold) {
        d.refuse(strf("a %.3g N bump on the payload (fault.push_force%s) and the %.3g N squeeze push the arm "
                      "behind it with %.3g N, more than its drive holds (%.3g N: model.current_limit x "
                      "model.force_per_amp, and its rail friction): the arm gives way and the payload with it, "
                      "whatever the controller does%s",
                      push, derived ? ", derived: enough to drive the softer spring 1.5x past ctl.fault_defl" : "",
                      t.f_in, push + t.f_in, hold,
                      derived ? "; a softer spring or a smaller ctl.fault_defl makes the fault reachable" : ""));
    }
    return {d.lines(), d.refusal()};
}

}  // namespace tandem
