#include "judge.hpp"

#include <algorithm>
#include <cmath>

#include "response.hpp"
#include "timing.hpp"

extern "C" {
#include "ctl_coop.h"
}

namespace tandem {

Shares allocation(const Params &p)
{
    Shares s{};
    ctl_alloc_shares(p.get("ctl.alloc"), p.get("ctl.alloc_fb"), p.get("model.k1"), p.get("model.k2"), &s.ff, &s.fb);
    return s;
}

double internal_force(const Params &p, const Sample &s)
{
    const double a = allocation(p).ff;
    return (1 - a) * s.truth.f[0] - a * s.truth.f[1];
}

double payload_error(const Record &r, int k) { return r.target.at(k).x - r.samples[k].truth.x_m; }

std::array<double, 2> arm_errors(const Record &r, int k)
{
    const Params &p = r.p;
    const Truth &t = r.samples[k].truth;
    const TargetSample x_md = r.target.at(k);
    const Shares sh = allocation(p);
    const double M = p.get("model.M");
    const double e = x_md.x - t.x_m, de = x_md.v - t.v_m;
    const double ff = M * x_md.a;                                                   /* eq. 3-30 */
    const double fb = M * p.get("ctl.kpmd") * e + M * p.get("ctl.kvmd") * de;     /* eq. 3-30, 3-41 */
    const double f_in = p.get("ctl.f_in");
    const double Fd[2] = {sh.ff * ff + sh.fb * fb + f_in, (1 - sh.ff) * ff + (1 - sh.fb) * fb - f_in};
    const double k_[2] = {p.get("model.k1"), p.get("model.k2")}, c_[2] = {p.get("model.c1"), p.get("model.c2")};
    std::array<double, 2> out{};
    for (int i = 0; i < 2; ++i) {
        const double x_id = t.x_m + (Fd[i] - c_[i] * (t.v[i] - t.v_m)) / k_[i]; /* eq. 3-27/3-28 (erratum) */
        out[i] = x_id - t.x[i];
    }
    return out;
}

double max_abs(const std::vector<double> &v)
{
    double m = 0;
    for (double x : v) {
        m = std::max(m, std::fabs(x));
    }
    return m;
}

double rms(const std::vector<double> &v)
{
    if (v.empty()) {
        return 0;
    }
    double s = 0;
    for (double x : v) {
        s += x * x;
    }
    return std::sqrt(s / v.size());
}

double mean_tail(const std::vector<double> &v, int n)
{
    if (v.empty()) {
        return 0;
    }
    const int m = std::min<int>(n, (int)v.size());
    double s = 0;
    for (int i = (int)v.size() - m; i < (int)v.size(); ++i) {
        s += v[i];
    }
    return s / m;
}

void judge_settling(const Record &r, const Checks &c, Report &rep, int n, bool judge_arms)
{
    const Params &p = r.p;
    const int a = r.action_cycle + 1;  // the first sample the action acts on
    n = std::min(n, r.size() - a);
    // the measured errors, from the truth and the commanded target
    auto em = r.slice(a, a + n, [&](const Sample &, int k) { return payload_error(r, k); });
    std::vector<double> ea[2];
    for (int k = a; k < a + n; ++k) {
        const auto e = arm_errors(r, k);
        ea[0].push_back(e[0]);
        ea[1].push_back(e[1]);
    }
    // the designed system starts from the measured state at the first sample:
    // rates of the payload error from the true velocity, of the arm errors by a
    // one-sided second-order difference (the errors jump at the action)
    theory::ErrorState x0;
    const TargetSample t0 = r.target.at(a);
    x0.e = Eigen::VectorXd::Constant(1, em[0]);
    x0.de = Eigen::VectorXd::Constant(1, t0.v - r.samples[a].truth.v_m);
    for (int i = 0; i < 2; ++i) {
        x0.ei.push_back(Eigen::VectorXd::Constant(1, ea[i][0]));
        x0.dei.push_back(Eigen::VectorXd::Constant(1, (-3 * ea[i][0] + 4 * ea[i][1] - ea[i][2]) / (2 * kPeriod)));
    }
    const auto sys = theory::linear_axis(p.get("model.M"), p.get("ctl.kpmd"), p.get("ctl.kvmd"),
                                         {p.get("ctl.kp1d"), p.get("ctl.kp2d")},
                                         {p.get("ctl.kv1d"), p.get("ctl.kv2d")}, {p.get("model.k1"), p.get("model.k2")});
    const auto des = theory::simulate(sys, x0, kPeriod, n);
    // settling times read off a centred average (the sensor noise the
    // controller acts on moves the arms by about a micrometre); the designed
    // responses pass through the same filter. The band is 2 % of the peak, or
    // noise_band_factor times the noise floor of the filtered error, whichever
    // is wider; the designed response is held to the same band. The noise
    // floor is what the controller sees: its sensors' readings on the bus at
    // rest over the 200 samples before the action (the deflections for the
    // arms, the payload position for the payload), through the same filter,
    // less their straight-line trend (a slow drift left from the grasp is not
    // noise).
    const int w = (int)c["settle_filter_samples"];
    const double k_noise = c["noise_band_factor"];
    auto noise = [&](const std::vector<double> &rest) {
        const auto v = theory::smooth(rest, w);
        const double n = (double)v.size(), tm = (n - 1) / 2;
        double mean = 0, slope = 0, den = 0;
        for (size_t k = 0; k < v.size(); ++k) {
            mean += v[k] / n;
        }
        for (size_t k = 0; k < v.size(); ++k) {
            slope += (k - tm) * (v[k] - mean);
            den += (k - tm) * (k - tm);
        }
        slope /= std::max(den, 1.0);
        std::vector<double> res;
        for (size_t k = 0; k < v.size(); ++k) {
            res.push_back(v[k] - mean - slope * (k - tm));
        }
        return rms(res);
    };
    const int rest_from = r.action_cycle - 200;
    const auto rest_payload = r.slice(rest_from, r.action_cycle, [](const Sample &s, int) { return s.sensed_xm; });
    std::vector<double> rest_arm[2];
    for (int i = 0; i < 2; ++i) {
        rest_arm[i] = r.slice(rest_from, r.action_cycle, [i](const Sample &s, int) { return s.sensed_defl[i]; });
    }
    struct Settled {
        double t, t_exp, band;
        bool by_noise;
    };
    auto settle = [&](const std::vector<double> &meas, const std::vector<double> &des, double floor) {
        const auto ms = theory::smooth(meas, w), ds = theory::smooth(des, w);
        const double rel = 0.02 * theory::peak_deviation(ms, 50), by_noise = k_noise * floor;
        const double band = std::max(rel, by_noise);
        return Settled{theory::settling_time_within(ms, kPeriod, band, 50),
                       theory::settling_time_within(ds, kPeriod, band, 50), band, by_noise > rel};
    };
    const Settled pay = settle(em, theory::component(des, -1, 0), noise(rest_payload));
    Settled arm{0, 0, 0, false};
    for (int i = 0; i < 2; ++i) {
        const Settled s = settle(ea[i], theory::component(des, i, 0), noise(rest_arm[i]));
        if (s.t >= arm.t) {
            arm = s;
        }
    }
    const double ps = pay.t, ps_exp = pay.t_exp, as = arm.t, as_exp = arm.t_exp;
    const double tol = c["settle_rel"];
    auto band_text = [&](const Settled &s) {
        return s.by_noise ? strf("band %.1f um: %.0fx the noise floor", s.band * 1e6, k_noise)
                          : strf("band %.1f um: 2 %% of the peak", s.band * 1e6);
    };
    rep.figures()["settle_filter_ms"] = w * kPeriod * 1e3;
    rep.figures()["payload_settle_s"] = ps;
    rep.figures()["expected_payload_settle_s"] = ps_exp;
    rep.figures()["arm_settle_s"] = as;
    rep.figures()["expected_arm_settle_s"] = as_exp;
    rep.figures()["payload_settle_band_m"] = pay.band;
    rep.figures()["payload_settle_band_by_noise"] = pay.by_noise;
    rep.figures()["arm_settle_band_m"] = arm.band;
    rep.figures()["arm_settle_band_by_noise"] = arm.by_noise;
    rep.figures()["initial_payload_error_m"] = em[0];
    rep.figures()["initial_arm_error_m"] = std::max(std::fabs(ea[0][0]), std::fabs(ea[1][0]));
    rep.check(std::fabs(ps - ps_exp) <= tol * ps_exp,
              strf("payload settles in %.1f ms, designed %.1f ms (within %.0f %%; %s)", ps * 1e3, ps_exp * 1e3,
                   tol * 100, band_text(pay).c_str()));
    const std::string arms =
        strf("arms settle in %.1f ms, designed %.1f ms (%s)", as * 1e3, as_exp * 1e3, band_text(arm).c_str());
    if (judge_arms) {
        rep.check(std::fabs(as - as_exp) <= tol * as_exp, arms + strf(" (within %.0f %%)", tol * 100));
    } else {
        // while a move's blends run, their jerk keeps the arm errors at a few um:
        // more than 2 % of the initial error, so the arm figure is reported, not judged
        rep.info(arms + " (reported, not judged)");
    }
}

void judge_tracking(const Record &r, const Checks &c, Report &rep, int from, const char *note)
{
    const Params &p = r.p;
    const int a = r.action_cycle + 1;
    const int move_end = a + (int)std::lround(p.get("scenario.duration") / kPeriod);
    const double f_in = p.get("ctl.f_in");
    auto err = r.slice(from, move_end + 500, [&](const Sample &, int k) { return -payload_error(r, k); });
    auto fin = r.slice(a, move_end + 500, [&](const Sample &s, int) { return internal_force(p, s); });
    double dev = 0;
    for (double x : fin) {
        dev = std::max(dev, std::fabs(x - f_in));
    }
    auto resid = r.slice(move_end + 100, move_end + 500, [&](const Sample &, int k) { return -payload_error(r, k); });
    const double mx = max_abs(err);
    auto &f = rep.figures();
    f["max_tracking_error_m"] = mx;
    f["rms_tracking_error_m"] = rms(err);
    f["internal_force_max_dev_n"] = dev;
    f["residual_vibration_m"] = max_abs(resid);
    f["final_position_m"] = r.samples.back().truth.x_m;
    f["final_target_m"] = r.target.final_x();
    f["start_position_m"] = r.rest_x;
    const double tol = c["max_tracking_error_m"], rel = c["internal_force_rel"];
    rep.check(mx <= tol, strf("max tracking error %.1f um (<= %.0f um)%s", mx * 1e6, tol * 1e6, note));
    rep.check(dev <= rel * f_in,
              strf("internal force deviation %.3f N (<= %.0f %% of %.1f N)", dev, 100 * rel, f_in));
}

}  // namespace tandem
