// judge.hpp - the identifiability verdict of a fit (see judge.cpp).
#pragma once

#include <Eigen/Dense>

#include "fit.hpp"

namespace tandem::calib {

// Fills res.sigma, res.correlation, res.identified and res.why from JtJ, the
// normal matrix of the whitened residuals (N_PARAMS square, a parameter's row
// zero where nothing depends on it; each row already weighted by its
// channel's correlation time), res.value and res.scale (JtJ is in the scaled
// parameters).
void judge(FitResult &res, const Eigen::MatrixXd &JtJ, const FitOptions &o);

}  // namespace tandem::calib
