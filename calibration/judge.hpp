// judge.hpp - the identifiability verdict of a fit (see judge.cpp).
#pragma once

#include <Eigen/Dense>

#include "fit.hpp"

namespace tandem::calib {

// Fills res.sigma, res.correlation, res.identified and res.why from JtJ, the
// normal matrix of the whitened residuals (N_PARAMS square, a parameter's row
// zero where nothing depends on it), res.value and res.scale (JtJ is in the
// scaled parameters) and res.corr_time.
void judge(FitResult &res, const Eigen::MatrixXd &JtJ, const FitOptions &o);

}  // namespace tandem::calib
