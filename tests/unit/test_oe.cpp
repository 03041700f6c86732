// The output-error fit (calibration/oe.cpp) on a recording made from a known
// model: both axes and the payload (fit.hpp's equations) integrated far finer
// than the fit integrates (64 substeps a sample against its 32), the rails'
// Coulomb friction a force capped at f_c that holds a still carriage, each
// drive's current loop first order at 1.5 kHz, under a PD servo on the
// quantised encoders (2.44 um) with a squeeze that changes, the deflection
// sensors with 2 um of Gaussian noise and 1 um steps. The cycles go through
// the calibration's own signals_of, so the fit sees what it would see on a
// bench. The truth is known exactly.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "fit.hpp"
#include "series.hpp"
#include "validate.hpp"
#include "tandem_proto.h"

using namespace tandem::calib;

namespace {

const double kTruth[N_PARAMS] = {5.07, 1000, 2.6, 2.6, 1.1, 5.07, 900, 1.4, 2.6, 1.1, 0.75};
constexpr double kCount = 0.01 / 4096;            // m per encoder count (10 mm lead, 4096 counts a turn)
constexpr double kForcePerAmp = 0.05 * 2 * M_PI / 0.01;  // N/A: 0.05 N m/A through the 10 mm lead
constexpr double kO2 = 0.05;                     // arm 2's zero from arm 1's (m)

// Returns the recording of `seconds` of the known model under the servo.
std::vector<Cycle> record(double seconds, unsigned seed)
{
    std::mt19937 rng(seed);
    std::normal_distribution<double> noise(0.0, 2e-6);
    const double *p[2] = {kTruth, kTruth + 5};
    const double h = 1e-3, hs = h / 64, tau = 1 / (2 * M_PI * 1500);
    const double F0 = 8;
    double x[2] = {F0 / p[0][1], kO2 - F0 / p[1][1]}, v[2] = {0, 0}, y = 0, vy = 0;
    double cur[2] = {F0, -F0}, held[2] = {F0, -F0}, next[2] = {F0, -F0};  // forces: the loop's, held, to hold next
    double last[2] = {x[0], x[1]};
    std::vector<Cycle> out;
    const size_t n = (size_t)(seconds / h);
    for (size_t k = 0; k < n; ++k) {
        const double t = (double)k * h;
        Cycle c;
        c.counter = (int)(k % 256);
        c.mode = TANDEM_PROTO_HB_CTRL_STATE_HOLD_CHOICE;
        c.present = c.defl_ok = c.commanded = c.sensors = c.cmd = true;
        double xq[2];
        for (int i = 0; i < 2; ++i) {
            c.fb[i] = c.enabled[i] = c.cmd_on[i] = true;
            c.counts[i] = std::round(x[i] / kCount);
            xq[i] = c.counts[i] * kCount;
            const double d = i == 0 ? x[0] - y : x[1] - kO2 - y;
            c.defl[i] = std::round((d + noise(rng)) * 1e6) * 1e-6;
        }
        // the servo: the payload's target moves (two sines and a telegraph
        // of 2 mm), the squeeze between 6 and 10 N, each hand's target its
        // spring's deflection away; PD on the quantised encoders
        const double yr = 0.01 * std::sin(2 * M_PI * 0.7 * t) + 0.004 * std::sin(2 * M_PI * 2.3 * t) +
                          ((k / 1300) % 2 ? 0.002 : -0.002);
        const double F = F0 + 2 * std::sin(2 * M_PI * 0.31 * t);
        const double xr[2] = {yr + F / p[0][1], kO2 + yr - F / p[1][1]};
        for (int i = 0; i < 2; ++i) {
            const double vq = (xq[i] - last[i]) / h;
            last[i] = xq[i];
            const double f = (i == 0 ? F : -F) + 20000 * (xr[i] - xq[i]) - 300 * vq;
            c.i_cmd[i] = f / kForcePerAmp;
            next[i] = c.i_cmd[i] * kForcePerAmp;
        }
        out.push_back(c);
        // the plant over the period: the drives hold the command of the cycle before
        for (int s = 0; s < 64; ++s) {
            const double e = std::exp(-hs / tau);
            double fs[2];
            for (int i = 0; i < 2; ++i) {
                const double avg = held[i] + (cur[i] - held[i]) * (tau / hs) * (1 - e);
                cur[i] = held[i] + (cur[i] - held[i]) * e;
                const double d = i == 0 ? x[0] - y : x[1] - kO2 - y;
                fs[i] = p[i][1] * d + p[i][2] * (v[i] - vy);
                const double free = v[i] + hs * (avg - fs[i] - p[i][3] * v[i]) / p[i][0];
                const double cap = hs * p[i][4] / p[i][0];
                v[i] = free > cap ? free - cap : (free < -cap ? free + cap : 0.0);
            }
            vy += hs * (fs[0] + fs[1]) / kTruth[M];
            for (int i = 0; i < 2; ++i) {
                x[i] += hs * v[i];
            }
            y += hs * vy;
        }
        for (int i = 0; i < 2; ++i) {
            held[i] = next[i];
        }
    }
    return out;
}

Signals signals(double seconds, unsigned seed)
{
    SignalOptions so;
    so.m_per_count = kCount;
    so.force_per_amp = kForcePerAmp;
    return signals_of(record(seconds, seed), so);
}

}  // namespace

TEST(OutputError, RecoversAKnownModelFromItsClosedLoopRecordingWithinTheBoundsAndItsSigma)
{
    const Signals s = signals(20, 1);
    double nominal[N_PARAMS];
    for (int q = 0; q < N_PARAMS; ++q) {
        nominal[q] = kTruth[q] * (q % 2 ? 1.25 : 0.8);  // 20-25 % off
    }
    FitOptions o;
    o.method = FitOptions::OUTPUT_ERROR;
    const FitResult r = fit(s, nominal, o);
    ASSERT_GT(r.oe_windows, 50);
    // the bounds set for a fit from a designed excitation: k 0.5 %, W and M 2 %, c and b 5 %, f_c 10 %
    const double bound[N_PARAMS] = {0.02, 0.005, 0.05, 0.05, 0.10, 0.02, 0.005, 0.05, 0.05, 0.10, 0.02};
    for (int q = 0; q < N_PARAMS; ++q) {
        EXPECT_TRUE(r.identified[q]) << param_key(q) << ": " << r.why[q];
        EXPECT_NEAR(r.value[q], kTruth[q], bound[q] * kTruth[q]) << param_key(q);
        EXPECT_NEAR(r.value[q], kTruth[q], 3 * r.sigma[q]) << param_key(q);
    }
    // the residuals are the sensors' noise: 2 um and the 1 um steps on the deflections
    EXPECT_NEAR(r.oe_rms[2], std::sqrt(4e-12 + 1e-12 / 12), 0.2e-6);
    EXPECT_NEAR(r.oe_rms[3], std::sqrt(4e-12 + 1e-12 / 12), 0.2e-6);
    EXPECT_EQ(r.oe_dropped, 0);
}

TEST(OutputError, AWrongCurrentLoopBandwidthShowsAsResidualsAboveTheSensorsNoise)
{
    // the fit told the drives are ten times slower than they are: the model
    // no longer follows, and its residuals say so
    const Signals s = signals(8, 2);
    FitOptions o;
    o.method = FitOptions::OUTPUT_ERROR;
    o.current_bw_hz = 150;
    const FitResult r = fit(s, kTruth, o);
    ASSERT_GT(r.oe_windows, 20);
    EXPECT_GT(r.oe_rms[2], 1.5 * std::sqrt(4e-12 + 1e-12 / 12));
}

TEST(Validation, TheTrueModelLeavesSmallDeflectionResidualCorrelationsAndAWrongSpringDoesNot)
{
    // on the model's own recording the deflections' residuals are near the
    // sensors' white noise: their correlations with themselves and with the
    // motor force stay small (each window's start, fitted, takes 6 of its 250
    // samples' freedom: a few lags reach the 99 % band), the fit near 100 %;
    // with k1 30 % off they follow the force and the fit falls
    const Signals s = signals(8, 3);
    FitOptions o;
    const Validation good = validate(s, kTruth, o);
    ASSERT_GT(good.windows, 20);
    double off[N_PARAMS];
    std::copy(kTruth, kTruth + N_PARAMS, off);
    off[K1] *= 1.3;
    const Validation bad = validate(s, off, o);
    auto peak = [](const std::vector<double> &v) {
        double m = 0;
        for (double x : v) {
            m = std::max(m, std::fabs(x));
        }
        return m;
    };
    for (int c : {2, 3}) {
        std::printf("%s: fit %.2f %%, autocorrelation peak %.3f, with the force %.3f (band %.3f); k1 off: %.2f %%, "
                    "%.3f, %.3f\n", good.out[c].name, good.out[c].fit_percent, peak(good.out[c].autocorr),
                    peak(good.out[c].xcorr), good.out[c].band, bad.out[c].fit_percent, peak(bad.out[c].autocorr),
                    peak(bad.out[c].xcorr));
        EXPECT_GT(good.out[c].fit_percent, 95) << good.out[c].name;
    }
    EXPECT_LT(peak(good.out[2].xcorr), 0.25 * peak(bad.out[2].xcorr));
    EXPECT_LT(peak(good.out[2].autocorr), 0.25 * peak(bad.out[2].autocorr));
    EXPECT_LT(bad.out[2].fit_percent, good.out[2].fit_percent - 20);
}
