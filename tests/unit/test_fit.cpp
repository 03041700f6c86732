// The calibration's fit (calibration/fit.cpp) on signals made from a known
// model: the equations of fit.hpp evaluated at a chosen truth, plus Gaussian
// noise of a chosen sigma on the measured side. The truth is known exactly, so
// the fit is judged against it and against its own reported sigma; and a
// parameter whose truth is zero shows the positivity bound at work.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <Eigen/Dense>

#include "fit.hpp"

using namespace tandem::calib;

namespace {

constexpr double kNoise = 0.01;  // N, on each axis's measured force
// N, on the payload's: M x''_m is the regressor that carries it there (the
// equation's target is 0), so its noise biases M by -(noise / rms of M x''_m)^2
// relative, errors in variables: 1e-6 at this level, 1e-4 at kNoise
constexpr double kPayloadNoise = 0.002;
constexpr size_t kSamples = 20000;

// the default testbed's values, roughly (W, k, c, b, f_c per axis, then M)
const double kTruth[N_PARAMS] = {5.06, 1000, 2.6, 2.6, 1.1, 5.07, 900, 1.4, 2.6, 1.1, 0.75};

Signals synth(const double truth[N_PARAMS], unsigned seed, double axis_noise = kNoise, size_t samples = kSamples)
{
    std::mt19937 rng(seed);
    std::normal_distribution<double> noise(0.0, kNoise), axis(0.0, axis_noise);
    Signals s;
    const double pi = std::acos(-1.0);
    for (size_t k = 0; k < samples; ++k) {
        const double t = (double)k * s.period;
        double f[2] = {0, 0};  // the springs' forces on the payload
        for (int i = 0; i < 2; ++i) {
            const double w1 = 2 * pi * (1.3 + 0.4 * i), w2 = 2 * pi * (3.7 - 0.5 * i), wd = 2 * pi * (2.1 + 0.6 * i);
            const double v = 0.1 * std::sin(w1 * t + i) + 0.04 * std::sin(w2 * t);
            const double a = 0.1 * w1 * std::cos(w1 * t + i) + 0.04 * w2 * std::cos(w2 * t);
            const double sgn = i == 0 ? 1 : -1;  // the two springs push the payload opposite ways
            const double d = sgn * 1e-3 * (1 + 0.5 * std::sin(wd * t + i)), dd = sgn * 0.5e-3 * wd * std::cos(wd * t + i);
            const double *p = truth + 5 * i;
            const double sv = v > 0 ? 1 : -1;
            s.a[i].push_back(a), s.v[i].push_back(v), s.d[i].push_back(d), s.dd[i].push_back(dd), s.s[i].push_back(sv);
            s.u[i].push_back(p[0] * a + p[1] * d + p[2] * dd + p[3] * v + p[4] * sv + axis(rng));
            s.axis_ok[i].push_back(std::fabs(v) > 2e-3);
            f[i] = p[1] * d + p[2] * dd;
        }
        s.am.push_back((f[0] + f[1] + noise(rng) * kPayloadNoise / kNoise) / truth[M]);
        s.payload_ok.push_back(1);
        s.t.push_back(t);
    }
    return s;
}

// axis 1's parameters by plain unbounded least squares (Eigen), for comparison
Eigen::VectorXd unbounded_axis1(const Signals &s)
{
    Eigen::MatrixXd A(0, 5);
    std::vector<double> rows, y;
    for (size_t k = 0; k < s.am.size(); ++k) {
        if (s.axis_ok[0][k]) {
            rows.insert(rows.end(), {s.a[0][k], s.d[0][k], s.dd[0][k], s.v[0][k], s.s[0][k]});
            y.push_back(s.u[0][k]);
        }
    }
    A = Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 5, Eigen::RowMajor>>(rows.data(), (long)y.size(), 5);
    return A.colPivHouseholderQr().solve(Eigen::Map<Eigen::VectorXd>(y.data(), (long)y.size()));
}

}  // namespace

TEST(Fit, RecoversAKnownModelWithinFourOfItsReportedSigmasAndMeasuresTheNoise)
{
    double nominal[N_PARAMS];
    for (int p = 0; p < N_PARAMS; ++p) {
        nominal[p] = kTruth[p] * (p % 2 ? 1.3 : 0.75);  // 25-30 % off
    }
    const FitResult r = fit(synth(kTruth, 7), nominal, FitOptions{});
    for (int p = 0; p < N_PARAMS; ++p) {
        EXPECT_TRUE(r.identified[p]) << param_key(p) << ": " << r.why[p];
        EXPECT_NEAR(r.value[p], kTruth[p], 4 * r.sigma[p]) << param_key(p);
        EXPECT_LT(r.sigma[p], 0.02 * kTruth[p]) << param_key(p);
    }
    for (int ch = 0; ch < 3; ++ch) {  // the residual rms is the noise put in
        const double put = ch < 2 ? kNoise : kPayloadNoise;
        EXPECT_NEAR(r.rms[ch], put, 0.1 * put) << "channel " << ch;
    }
}

TEST(Fit, AParameterWhoseTruthIsZeroIsGivenNearZeroNeverNegative)
{
    double truth[N_PARAMS];
    std::copy(kTruth, kTruth + N_PARAMS, truth);
    truth[B1] = 0;  // no viscous friction on axis 1: noise alone sets the sign of a free fit
    int negative_free = 0;
    for (unsigned seed = 1; seed <= 8; ++seed) {
        const Signals s = synth(truth, seed);
        negative_free += unbounded_axis1(s)(3) < 0;
        const FitResult r = fit(s, kTruth, FitOptions{});
        EXPECT_GE(r.value[B1], 0.0) << "seed " << seed;
        EXPECT_TRUE(r.identified[B1]) << "seed " << seed << ": a zero the data pin is a value: " << r.why[B1];
        EXPECT_LT(r.value[B1], 4 * r.sigma[B1]) << "seed " << seed;
        EXPECT_LT(r.sigma[B1], 0.01 * kTruth[B1]) << "seed " << seed << ": 1 sigma a small share of the nominal";
        for (int p : {W1, K1, C1, FC1, K2, M}) {
            EXPECT_NEAR(r.value[p], truth[p], 4 * r.sigma[p]) << param_key(p) << " seed " << seed;
        }
    }
    EXPECT_GE(negative_free, 1) << "no seed tried a free fit below zero";
}

TEST(Fit, WhereTheDataAskForANegativeValueTheBoundHoldsItAtZeroAndGivesNoValue)
{
    // an axis whose measured force falls with speed (as no friction does, but
    // an unmodelled effect can): its free fit of b1 is 25 sigma below zero
    double truth[N_PARAMS];
    std::copy(kTruth, kTruth + N_PARAMS, truth);
    truth[B1] = -0.05;
    const Signals s = synth(truth, 3);
    ASSERT_LT(unbounded_axis1(s)(3), -0.04);
    const FitResult r = fit(s, kTruth, FitOptions{});
    EXPECT_GE(r.value[B1], 0.0);
    EXPECT_LT(r.value[B1], 1e-9) << "the bound is active: b1 sits on it";
    EXPECT_FALSE(r.identified[B1]) << "a zero the data contradict is no value";
    EXPECT_NE(r.why[B1].find("ask for"), std::string::npos) << r.why[B1];
    EXPECT_NEAR(r.free[B1], truth[B1], 4 * r.sigma[B1]) << "the unbounded minimum is where the data point";
    for (int p = 0; p < N_PARAMS; ++p) {
        EXPECT_GE(r.value[p], 0.0) << param_key(p);
    }
    for (int p : {K1, K2, C2, B2, FC2, W2, M}) {  // what the bound does not touch still fits
        EXPECT_NEAR(r.value[p], truth[p], 4 * r.sigma[p]) << param_key(p);
    }
}

TEST(Fit, AParameterFarBelowItsNominalThatTheDataBarelyPinIsRefused)
{
    // a little Coulomb friction (0.25 N against a nominal 1.5 N) under 3 N of
    // noise on 2000 samples: 1 sigma about 0.15 N, far over a quarter of the
    // value and of the 0.1 N that matters; a share of the nominal would pass it
    double truth[N_PARAMS];
    std::copy(kTruth, kTruth + N_PARAMS, truth);
    truth[FC1] = 0.25;
    double nominal[N_PARAMS];
    std::copy(kTruth, kTruth + N_PARAMS, nominal);
    nominal[FC1] = 1.5;
    const FitResult r = fit(synth(truth, 5, 3.0, 2000), nominal, FitOptions{});
    EXPECT_GT(r.sigma[FC1], 0.25 * std::max(r.value[FC1], param_floor(FC1)));
    EXPECT_LT(r.sigma[FC1], 0.25 * nominal[FC1]);
    EXPECT_FALSE(r.identified[FC1]) << r.value[FC1] << " +- " << r.sigma[FC1];
    EXPECT_NE(r.why[FC1].find("1 sigma"), std::string::npos) << r.why[FC1];
}
