#include "report.hpp"

#include <algorithm>
#include <cmath>

namespace tandem::calib {

namespace {

// the seconds of the recording the fit used (1 kHz samples; the busiest channel)
double held_s(const FitResult &r) { return std::max({r.samples[0], r.samples[1], r.samples[2]}) / 1000.0; }

}  // namespace

double record_for_bound(const FitResult &r, int p)
{
    // the noise's share of sigma shrinks as one over the root of the samples, the model error's does not:
    // the factor that brings the 95 % interval inside the bound; 0 where it is inside already, where the
    // parameter is not given, or where the model error alone is wider (no recording would do). A value
    // near zero is held to the bound of its floor, as the judge holds it.
    if (!r.identified[p]) {
        return 0;
    }
    const double v = std::max(std::fabs(r.value[p]), param_floor(p)), model = r.model_error * r.value[p];
    const double noise2 = r.sigma[p] * r.sigma[p] - model * model;
    const double half = param_bound(p) * v / 1.96;  // the 1 sigma that puts the 95 % interval on the bound
    const double room2 = half * half - model * model;
    if (room2 <= 0 || noise2 <= room2) {
        return 0;
    }
    return noise2 / room2;
}

bool print_table(FILE *o, const FitResult &r, const FitOptions &fo)
{
    std::fprintf(o, "%-16s %12s %12s %12s %12s %9s\n", "parameter", "nominal", "fitted", "1 sigma", "95 % (+-)",
                 "change");
    bool all = true;
    for (int p = 0; p < N_PARAMS; ++p) {
        if (r.identified[p]) {
            std::fprintf(o, "%-16s %12.5g %12.5g %12.3g %12.3g %+8.1f %%  %s\n", param_key(p), r.nominal[p],
                         r.value[p], r.sigma[p], 1.96 * r.sigma[p], 100 * (r.value[p] / r.nominal[p] - 1),
                         param_unit(p));
        } else {
            all = false;
            std::fprintf(o, "%-16s %12.5g %12s %12s %12s %9s  not identified: %s\n", param_key(p), r.nominal[p], "-",
                         "-", "-", "-", r.why[p].c_str());
        }
    }
    if (r.samples[0] + r.samples[1] + r.samples[2] == 0) {
        std::fprintf(o, "no sample to fit: the recording holds no excitation of the held payload (record one with "
                        "./tandem hil run identify --log FILE)\n");
        return all;
    }
    std::fprintf(o, "residual rms: axis 1 %.4f N, axis 2 %.4f N, payload %.4f N (correlation time %.1f samples)\n",
                 r.rms[0], r.rms[1], r.rms[2], r.corr_time);
    for (int p = 0; p < N_PARAMS; ++p) {
        const double longer = record_for_bound(r, p), used = held_s(r);
        if (longer > 1) {
            std::fprintf(o, "%s: +-%.1f %% at 95 %%, wider than the %.1f %% a calibration is held to; about %.1f "
                            "times the %.1f s of excitation this fit used (%.0f s) would pin it\n",
                         param_key(p), 100 * 1.96 * r.sigma[p] / std::max(std::fabs(r.value[p]), param_floor(p)),
                         100 * param_bound(p), longer, used, std::ceil(longer * used));
        }
    }
    if (r.oe_windows) {
        std::fprintf(o, "output error (the values above): %ld windows of %d samples (%ld the model did not follow, "
                        "dropped); residual rms: encoders %.2f, %.2f um, deflections %.2f, %.2f um\n",
                     r.oe_windows, fo.oe_window, r.oe_dropped, 1e6 * r.oe_rms[0], 1e6 * r.oe_rms[1],
                     1e6 * r.oe_rms[2], 1e6 * r.oe_rms[3]);
        if (r.oe_restarted) {
            std::fprintf(o, "output error: from the equation-error values the model followed no window to 3 times "
                            "the sensors' noise (a wrong minimum); solved again from the nominal model, the better "
                            "of the two kept\n");
        }
    }
    return all;
}

void print_validation(FILE *o, const Validation &v, const std::string &on)
{
    if (!v.windows) {
        std::fprintf(o, "validation on %s: nothing checked (no window of a held payload to integrate over, or a "
                        "model with a mass not positive)\n", on.c_str());
        return;
    }
    std::fprintf(o, "validation on %s (%ld windows of %ld samples, the model integrated from the currents):\n",
                 on.c_str(), v.windows, v.samples / v.windows);
    std::fprintf(o, "  %-13s %7s   %-34s %s\n", "output", "fit %", "residuals white (lags 1-25)",
                 "uncorrelated with the input (lags -25..25)");
    for (const OutputCheck &c : v.out) {
        char w[64], x[64];
        std::snprintf(w, sizeof w, "%s (%d outside the 99 %% band)",
                      c.auto_outside > kAllowed(kLags) ? "no" : "yes", c.auto_outside);
        std::snprintf(x, sizeof x, "%s (%d outside)", c.x_outside > kAllowed(2 * kLags + 1) ? "no" : "yes",
                      c.x_outside);
        std::fprintf(o, "  %-13s %7.2f   %-34s %s\n", c.name, c.fit_percent, w, x);
    }
}

nlohmann::json validation_json(const Validation &v, const std::string &on)
{
    nlohmann::json j;
    j["recording"] = on;
    j["windows"] = v.windows;
    j["samples"] = v.samples;
    for (const OutputCheck &c : v.out) {
        j["outputs"][c.name] = {{"fit_percent", c.fit_percent}, {"autocorr", c.autocorr}, {"xcorr", c.xcorr},
                                {"band", c.band}, {"autocorr_outside", c.auto_outside},
                                {"xcorr_outside", c.x_outside}};
    }
    return j;
}

// the fit's figures and parameters (with 95 % intervals and the reason for
// each one refused) as tandem_calibrate --json writes them
nlohmann::json fit_json(const FitResult &r, const FitOptions &fo)
{
    nlohmann::json j;
    j["samples"] = {r.samples[0], r.samples[1], r.samples[2]};
    j["residual_rms_n"] = {r.rms[0], r.rms[1], r.rms[2]};
    j["solve_s"] = r.solve_s;
    j["iterations"] = r.iterations;
    j["corr_time_samples"] = r.corr_time;
    j["method"] = r.oe_windows ? "output error" : "equation error";
    if (r.oe_windows) {
        j["output_error"] = {{"windows", r.oe_windows}, {"windows_dropped", r.oe_dropped},
                             {"restarted_from_nominal", r.oe_restarted},
                             {"window_samples", fo.oe_window},
                             {"encoder_rms_m", {r.oe_rms[0], r.oe_rms[1]}},
                             {"deflection_rms_m", {r.oe_rms[2], r.oe_rms[3]}},
                             {"corr_time_samples",
                              {r.oe_corr_time[0], r.oe_corr_time[1], r.oe_corr_time[2], r.oe_corr_time[3]}}};
    }
    j["normal_min_eigenvalue"] = r.weakest;  // of the normalised normal matrix, as a share of its largest
    for (int p = 0; p < N_PARAMS; ++p) {
        auto &e = j["parameters"][param_key(p)];
        e["nominal"] = r.nominal[p];
        e["scale"] = r.scale[p];
        e["identified"] = r.identified[p];
        if (r.identified[p]) {
            e["value"] = r.value[p];
            e["sigma"] = r.sigma[p];
            e["ci95"] = 1.96 * r.sigma[p];
            if (const double longer = record_for_bound(r, p); longer > 0) {  // this many times as long would pin it
                e["record_longer_for_bound"] = longer;
            }
        } else {
            e["why"] = r.why[p];
        }
    }
    for (int p = 0; p < N_PARAMS && !r.correlation.empty(); ++p) {  // the correlation matrix, where fitted
        for (int q = 0; q < N_PARAMS; ++q) {
            j["correlation"][param_key(p)][param_key(q)] = r.correlation[(size_t)p][(size_t)q];
        }
    }
    return j;
}

}  // namespace tandem::calib
