// validate.hpp - a model checked against a recording, as system
// identification does it: the model integrated over windows of the
// recording from the motor currents (oe.hpp's simulation; only each
// window's start is fitted, the parameters held), and per output (both
// encoders, both deflection sensors)
//   - the fit % (MATLAB compare's figure): 100 (1 - |y - y_model| / |y - mean y|),
//     the mean taken per window, so that a model which only holds each
//     window's start scores 0 %;
//   - the residuals' autocorrelation at lags 1..kLags and their correlation
//     with the input (the motor force of the output's axis) at lags
//     -kLags..kLags, against the 99 % band of white noise, 2.58 / sqrt(N)
//     (MATLAB resid's test), each pair inside one window. A sequence is
//     called white (uncorrelated) where no more lags fall outside than
//     kAllowed(lags): 1 of 25, 2 of 51 (a white sequence has one lag of 25
//     outside the 99 % band 22 % of the time, two 2.4 %).
#pragma once

#include <string>
#include <vector>

#include "fit.hpp"
#include "series.hpp"

namespace tandem::calib {

constexpr int kLags = 25;
constexpr int kAllowed(int lags) { return lags < 40 ? 1 : 2; }

struct OutputCheck {
    const char *name;
    double fit_percent = 0;
    std::vector<double> autocorr;  // lags 1..kLags
    std::vector<double> xcorr;     // lags -kLags..kLags
    double band = 0;               // the 99 % band of white noise
    int auto_outside = 0, x_outside = 0;
};

struct Validation {
    long windows = 0, samples = 0;
    OutputCheck out[4];
};

// The model `value` (each parameter's value; a parameter not identified at
// its nominal) checked on the signals s. windows = 0 where s has none, or
// where the model cannot be integrated (a mass not positive, no solution).
Validation validate(const Signals &s, const double value[N_PARAMS], const FitOptions &o);

}  // namespace tandem::calib
