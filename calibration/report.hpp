// report.hpp - what tandem_calibrate prints and writes of a fit and of a
// validation: the table, the residuals' lines, the validation's figures.
#pragma once

#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>

#include "fit.hpp"
#include "validate.hpp"

namespace tandem::calib {

// the table of parameters (nominal, fitted, 1 sigma, 95 %, change) and the
// residuals; returns whether every parameter was identified
bool print_table(FILE *o, const FitResult &r, const FitOptions &fo);

// how many times as much such recording would bring parameter p's 95 % interval inside the precision a
// calibration is held to (param_bound); 0 where it is inside already or p is not given
double record_for_bound(const FitResult &r, int p);

// the fit as --json writes it
nlohmann::json fit_json(const FitResult &r, const FitOptions &fo);

// the validation's figures, `on` naming the recording it was checked on
void print_validation(FILE *o, const Validation &v, const std::string &on);
nlohmann::json validation_json(const Validation &v, const std::string &on);

}  // namespace tandem::calib
