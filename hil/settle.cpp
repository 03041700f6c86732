// settle.cpp - judging a settling response from the outside: the measured
// payload and arm errors (truth and the commanded target) against the designed
// error system of the theory started from the same state. See docs/hil.md,
// "Settling".
#include <algorithm>
#include <cmath>

#include "judge.hpp"
#include "response.hpp"
#include "timing.hpp"

namespace tandem {
namespace {

// The band of a settling time may be set too tight or too loose by this much
// (the noise estimate, 1 ms steps): a settling time is judged against the
// designed ones for the band this much wider and narrower, so that an
// overshoot peaking right at the band does not decide a verdict.
constexpr double kBandSlack = 0.2;
// Whatever the tolerance, a settling time read off a w-sample centred
// average may come w/2 samples early or late (the average smears the last
// crossing), and two more late: the loop acts one period after it samples,
// and times are read in whole periods. This matters for arms that settle in
// a few filter widths.
double early_slack(int w) { return 0.5 * w * kPeriod; }
double late_slack(int w) { return (0.5 * w + 2) * kPeriod; }

// rms of v about its straight-line trend
double detrended_rms(const std::vector<double> &v)
{
    const double n = (double)v.size(), tm = (n - 1) / 2;
    double mean = 0, slope = 0, den = 0;
    for (double x : v) {
        mean += x / n;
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
}

// The jitter left in a w-sample centred average of v, estimated from what the
// average takes out of v (white jitter of rms s leaves s / sqrt(w) in the
// average and takes s sqrt(1 - 1/w) out).
double filtered_jitter(const std::vector<double> &v, int w)
{
    if (w < 2 || v.size() < (size_t)(4 * w)) {
        return 0;
    }
    const auto s = theory::smooth(v, w);
    std::vector<double> hf;
    for (size_t k = w; k + w < v.size(); ++k) {
        hf.push_back(v[k] - s[k]);
    }
    return rms(hf) / std::sqrt((double)(w - 1));
}

// which of the three set a settling band
enum class BandBy { Peak, Noise, Residual };

struct Settled {
    double t, t_exp, t_lo, t_hi, band, residual, centre;
    BandBy by;
};

// The measured settling time of meas and the designed one of des for the same
// band. The band is the widest of: 2 % of the peak; k_noise times the noise
// floor (`floor`, or the jitter of meas while it settles if wider); and the
// residual, the peak-to-peak range meas keeps once settled (from 1.5 designed
// 2 % settling times on): an axis held by the rail's static friction comes to
// rest anywhere within a few um and may slip once more within that range, an
// arm holds its position to an encoder count or two, and neither is the
// poles' doing.
// Settled means within the band (either way) of the residual's centre; the
// residual's whole range as the band's half-width leaves the slips inside it
// room. The measured time is read within three times the designed one.
Settled settle(const std::vector<double> &meas, const std::vector<double> &des, double floor, int w, double k_noise)
{
    const auto ms = theory::smooth(meas, w), ds = theory::smooth(des, w);
    const double rel = 0.02 * theory::peak_deviation(ms, 50);
    const double t_rel = theory::settling_time_within(ds, kPeriod, rel, 50);
    // the jitter while it settles, over what follows the designed 2 % time
    const size_t from = std::min((size_t)std::lround(t_rel / kPeriod), meas.size());
    const std::vector<double> after(meas.begin() + from, meas.end());
    const double by_noise = k_noise * std::max(floor, filtered_jitter(after, w));
    // the residual range and its centre
    const size_t rest = std::min((size_t)std::lround(1.5 * t_rel / kPeriod), ms.size() - 1);
    const auto [lo, hi] = std::minmax_element(ms.begin() + rest, ms.end());
    const double residual = *hi - *lo, centre = 0.5 * (*hi + *lo);
    Settled s{};
    s.residual = residual;
    s.centre = centre;
    s.band = std::max({rel, by_noise, residual});
    s.by = s.band == residual ? BandBy::Residual : s.band == by_noise ? BandBy::Noise : BandBy::Peak;
    s.t_exp = theory::settling_time_within(ds, kPeriod, s.band, 50);
    s.t_lo = theory::settling_time_within(ds, kPeriod, s.band * (1 + kBandSlack), 50);
    s.t_hi = theory::settling_time_within(ds, kPeriod, s.band / (1 + kBandSlack), 50);
    const size_t within = std::min(ms.size(), (size_t)std::lround(3 * s.t_hi / kPeriod) + 20);
    for (size_t k = within; k-- > 0;) {
        if (std::fabs(ms[k] - centre) > s.band) {
            s.t = (k + 1) * kPeriod;
            break;
        }
    }
    return s;
}

}  // namespace

double designed_decay_time(const Params &p, double e0, double below)
{
    const auto sys = theory::linear_axis(true_M(p), p.get("ctl.kpmd"), p.get("ctl.kvmd"),
                                         {p.get("ctl.kp1d"), p.get("ctl.kp2d")},
                                         {p.get("ctl.kv1d"), p.get("ctl.kv2d")}, {true_k(p, 0), true_k(p, 1)});
    theory::ErrorState x0;
    x0.e = Eigen::VectorXd::Constant(1, e0);
    x0.de = Eigen::VectorXd::Zero(1);
    for (int i = 0; i < 2; ++i) {
        x0.ei.push_back(Eigen::VectorXd::Zero(1));
        x0.dei.push_back(Eigen::VectorXd::Zero(1));
    }
    const int n = (int)std::lround(10.0 / kPeriod);
    const auto e = theory::component(theory::simulate(sys, x0, kPeriod, n), -1, 0);
    for (int k = n; k-- > 0;) {
        if (std::fabs(e[k]) > below) {
            return (k + 1) * kPeriod;
        }
    }
    return 0;
}

void judge_settling(const Record &r, const Checks &c, Report &rep, int n, bool at_rest)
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
    const auto sys = theory::linear_axis(true_M(p), p.get("ctl.kpmd"), p.get("ctl.kvmd"),
                                         {p.get("ctl.kp1d"), p.get("ctl.kp2d")},
                                         {p.get("ctl.kv1d"), p.get("ctl.kv2d")}, {true_k(p, 0), true_k(p, 1)});
    const auto des = theory::simulate(sys, x0, kPeriod, n);
    // Settling times are read off a centred average of settle_filter_samples;
    // the designed responses pass through the same filter and are held to the
    // same band (see settle() for the band). The noise floor is the
    // widest of: the sensors' readings on the bus at rest over the 200 samples
    // before the action (the deflections for the arms, the payload position for
    // the payload); the judged error itself at rest (truth), which carries what
    // the controller does with that noise; and the jitter of the error while
    // it settles. Each through the same filter, less its straight-line trend.
    // For the arms, no less than the encoder's quantisation noise.
    const int w = (int)c["settle_filter_samples"];
    const double k_noise = c["noise_band_factor"];
    const int rest_from = r.action_cycle - 200;
    auto rest_floor = [&](auto f) { return detrended_rms(theory::smooth(r.slice(rest_from, r.action_cycle, f), w)); };
    const double pay_floor =
        std::max(rest_floor([](const Sample &s, int) { return s.sensed_xm; }),
                 rest_floor([&](const Sample &, int k) { return payload_error(r, k); }));
    const Settled pay = settle(em, theory::component(des, -1, 0), pay_floor, w, k_noise);
    Settled arm{};
    for (int i = 0; i < 2; ++i) {
        // an arm's position is read in encoder counts: a uniform quantiser's noise
        const double quantum = p.get("plant.lead") / p.get("plant.enc_cpr") / std::sqrt(12.0);
        const double floor = std::max({rest_floor([i](const Sample &s, int) { return s.sensed_defl[i]; }),
                                       rest_floor([&](const Sample &, int k) { return arm_errors(r, k)[i]; }), quantum});
        const Settled s = settle(ea[i], theory::component(des, i, 0), floor, w, k_noise);
        if (i == 0 || s.t - s.t_exp > arm.t - arm.t_exp) {
            arm = s;  // the arm further behind its design
        }
    }
    const double tol = c["settle_rel"];
    auto band_text = [&](const Settled &s) {
        switch (s.by) {
        case BandBy::Noise:
            return strf("band %.1f um: %gx the noise floor", s.band * 1e6, k_noise);
        case BandBy::Residual:
            return strf("band %.1f um: the residual range at rest", s.band * 1e6);
        default:
            return strf("band %.1f um: 2 %% of the peak", s.band * 1e6);
        }
    };
    rep.figure(fig::settle_filter_ms, w * kPeriod * 1e3);
    rep.figure(fig::payload_settle_s, pay.t);
    rep.figure(fig::expected_payload_settle_s, pay.t_exp);
    rep.figure(fig::expected_payload_settle_lo_s, pay.t_lo);
    rep.figure(fig::expected_payload_settle_hi_s, pay.t_hi);
    rep.figure(fig::arm_settle_s, arm.t);
    rep.figure(fig::expected_arm_settle_s, arm.t_exp);
    rep.figure(fig::expected_arm_settle_lo_s, arm.t_lo);
    rep.figure(fig::expected_arm_settle_hi_s, arm.t_hi);
    rep.figure(fig::payload_settle_band_m, pay.band);
    rep.figure(fig::payload_settle_band_by_noise, pay.by == BandBy::Noise);
    rep.figure(fig::payload_settle_band_by_residual, pay.by == BandBy::Residual);
    rep.figure(fig::payload_residual_m, pay.residual);
    rep.figure(fig::arm_settle_band_m, arm.band);
    rep.figure(fig::arm_settle_band_by_noise, arm.by == BandBy::Noise);
    rep.figure(fig::arm_settle_band_by_residual, arm.by == BandBy::Residual);
    rep.figure(fig::arm_residual_m, arm.residual);  // it widens the arms' band; noise-driven jitter, not judged
    rep.figure(fig::initial_payload_error_m, em[0]);
    rep.figure(fig::initial_arm_error_m, std::max(std::fabs(ea[0][0]), std::fabs(ea[1][0])));
    // within settle_rel of the designed times for the band give or take
    // kBandSlack, with the filter's and the loop's slack
    auto ok = [&](const Settled &s) {
        return s.t >= (1 - tol) * s.t_lo - early_slack(w) && s.t <= (1 + tol) * s.t_hi + late_slack(w);
    };
    auto text = [&](const char *what, const Settled &s) {
        return strf("%s settle in %.1f ms, designed %.1f ms (%.1f-%.1f ms for the band -/+ %.0f %%; within %.0f %%; %s)",
                    what, s.t * 1e3, s.t_exp * 1e3, s.t_lo * 1e3, s.t_hi * 1e3, kBandSlack * 100, tol * 100,
                    band_text(s).c_str());
    };
    rep.figure(fig::payload_settled_at_m, pay.centre);
    if (!at_rest) {
        // a moving target: the move's own tracking error, which the designed
        // error system leaves out, builds up under the settling and shifts
        // where and how it settles; the time is reported, the tracking judged
        rep.info(text("payload", pay) + strf(" (reported, not judged: it settles %.1f um off, under the move's own "
                                             "tracking error)", pay.centre * 1e6));
    } else {
        rep.check(ok(pay), text("payload", pay));
    }
    // what the payload keeps at rest is small against what it started from
    const double res_rel = c["residual_rel"];
    rep.check(pay.residual <= res_rel * std::fabs(em[0]),
              strf("payload residual range at rest %.1f um (<= %.0f %% of the initial %.1f um)", pay.residual * 1e6,
                   res_rel * 100, std::fabs(em[0]) * 1e6));
    if (at_rest) {
        rep.check(ok(arm), text("arms", arm));
    } else {
        // while a move's blends run, their jerk keeps the arm errors at a few um:
        // more than 2 % of the initial error, so the arm figure is reported, not judged
        rep.info(text("arms", arm) + " (reported, not judged)");
    }
}

}  // namespace tandem
