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

double true_M(const Params &p) { return p.get("plant.payload_mass") + 2 * p.get("plant.pad_mass"); }
double true_k(const Params &p, int i) { return p.get(i == 0 ? "plant.k1" : "plant.k2"); }
double true_c(const Params &p, int i) { return p.get(i == 0 ? "plant.c1" : "plant.c2"); }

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
    const double M = true_M(p);
    const double e = x_md.x - t.x_m, de = x_md.v - t.v_m;
    const double ff = M * x_md.a;                                                   /* eq. 3-30 */
    const double fb = M * p.get("ctl.kpmd") * e + M * p.get("ctl.kvmd") * de;     /* eq. 3-30, 3-41 */
    const double f_in = p.get("ctl.f_in");
    const double Fd[2] = {sh.ff * ff + sh.fb * fb + f_in, (1 - sh.ff) * ff + (1 - sh.fb) * fb - f_in};
    const double k_[2] = {true_k(p, 0), true_k(p, 1)}, c_[2] = {true_c(p, 0), true_c(p, 1)};
    std::array<double, 2> out{};
    for (int i = 0; i < 2; ++i) {
        const double x_id = t.x_m + (Fd[i] - c_[i] * (t.v[i] - t.v_m)) / k_[i]; /* eq. 3-27/3-28 (erratum) */
        out[i] = x_id - t.x[i];
    }
    return out;
}

int tracking_end(const Record &r)
{
    return r.action_cycle + 1 + cycles(r.p.get("scenario.duration")) + cycles(kTrackingAfterMove);
}

void judge_tracking(const Record &r, const Checks &c, Report &rep, int from, const char *note)
{
    const Params &p = r.p;
    const int a = r.action_cycle + 1;
    const int end = tracking_end(r), move_end = end - cycles(kTrackingAfterMove);
    const double f_in = p.get("ctl.f_in");
    auto err = r.slice(from, end, [&](const Sample &, int k) { return -payload_error(r, k); });
    auto fin = r.slice(a, end, [&](const Sample &s, int) { return internal_force(p, s); });
    double dev = 0;
    for (double x : fin) {
        dev = std::max(dev, std::fabs(x - f_in));
    }
    auto resid = r.slice(move_end + cycles(kSettledAfterMove), end, [&](const Sample &, int k) { return -payload_error(r, k); });
    const double mx = max_abs(err);
    rep.figure(fig::max_tracking_error_m, mx);
    rep.figure(fig::rms_tracking_error_m, rms(err));
    rep.figure(fig::internal_force_max_dev_n, dev);
    rep.figure(fig::residual_vibration_m, max_abs(resid));
    rep.figure(fig::final_position_m, r.samples.back().truth.x_m);
    rep.figure(fig::final_target_m, r.target.final_x());
    rep.figure(fig::start_position_m, r.rest_x);
    const double tol = c["max_tracking_error_m"], rel = c["internal_force_rel"];
    rep.check(mx <= tol, strf("max tracking error %.1f um (<= %.0f um)%s", mx * 1e6, tol * 1e6, note));
    rep.check(dev <= rel * f_in,
              strf("internal force deviation %.3f N (<= %.0f %% of %.1f N)", dev, 100 * rel, f_in));
}

}  // namespace tandem
