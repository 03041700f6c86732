// fit.hpp - the calibration: the equations of motion of each axis and of the
// payload, as the HIL's testbed and the thesis's model have them,
//   W_i x''_i = u_i - (k_i d_i + c_i d'_i) - b_i x'_i - f_c,i sign(x'_i)
//   M x''_m   = (k_1 d_1 + c_1 d'_1) + (k_2 d_2 + c_2 d'_2)
// (d_i the tip deflection the sensor node reads, the spring's force pushing
// the pad toward the payload; u_i the motor force, the commanded current by
// the motor's force per ampere, which is not fitted: it sets the scale), in
// equation-error form on signals that all went through one zero-phase
// low-pass. Solved on Ceres: each residual whitened by its channel's noise
// (measured in a first pass), a Huber loss, the parameters bounded to be
// positive, the covariance from Ceres (corrected for the residuals'
// correlation in time by the filter). A parameter the data do not pin is
// named with why, and no value is given for it.
#pragma once

#include <string>
#include <vector>

#include "series.hpp"

namespace tandem::calib {

// the fitted parameters, in this order
enum Param { W1, K1, C1, B1, FC1, W2, K2, C2, B2, FC2, M, N_PARAMS };
const char *param_key(int p);   // its model.* name
const char *param_unit(int p);
double param_floor(int p);      // the smallest magnitude of it that matters (a nominal of 0 is fitted on it)
double param_bound(int p);      // the precision a calibration is held to, a share of the value

struct FitOptions {
    double max_rel_sigma = 0.25;  // a parameter whose 1 sigma is a larger share of it (or of its floor) is not identified
    double max_correlation = 0.995;  // a correlation named in the reason where the 1 sigma is too large
    double weak_eigen = 1e-4;  // a direction of the normalised normal matrix below this share of the largest is weak
    double weak_vif = 10;      // a parameter whose variance such directions inflate more than this is not given,
    double weak_share = 0.5;   // nor one whose variance is more than this share theirs
    bool robust = true;
    int threads = 1;           // Ceres' threads (tandem_calibrate --threads)
    // the model in equation-error form, or then in output-error form (oe.hpp)
    // from the equation-error values
    enum Method { EQUATION_ERROR, OUTPUT_ERROR } method = EQUATION_ERROR;
    int oe_window = 250;       // samples each of its windows spans
    // the output-error model's own error, a share of each value added to its
    // 1 sigma (the rails' friction as a force capped per substep against the
    // plant's, the current loop's shape, the dampers' substeps): measured,
    // 0.3-0.5 % on the viscous terms of transport logs at 3 sigma without it
    double oe_model_error = 0.003;
    // the equation-error model's own error, likewise: the plant's integration at its substeps against the
    // continuous model (measured at the HIL's default 2 substeps: M 0.07-0.19 % low at 2-3 sigma without it)
    double ee_model_error = 0.001;
    double current_bw_hz = 1500;  // the drives' current loop, first order (a datasheet figure, like the motor constant)
};

struct FitResult {
    double nominal[N_PARAMS], value[N_PARAMS], sigma[N_PARAMS];
    double free[N_PARAMS];         // the last pass's unbounded minimum (= value where no bound was needed)
    double scale[N_PARAMS];        // what each parameter is fitted over: |nominal|, or a floor where that is ~0
    bool identified[N_PARAMS];
    std::string why[N_PARAMS];     // where not identified
    double rms[3];                 // residual rms per channel: axis 1, axis 2, payload (N)
    long samples[3];               // samples each channel used
    double weakest;                // the normalised normal matrix's smallest eigenvalue, as a share of its largest
    double corr_time;              // the residuals' integrated autocorrelation (samples)
    long oe_dropped = 0;           // its windows the model did not follow (dropped)
    bool oe_restarted = false;     // its first solve followed no window: solved again from the nominal model
    long oe_windows = 0;           // the output-error fit's windows (0: the equation-error fit's values stand)
    double model_error = 0;        // the share of each value its sigma holds for the model's own error
    double oe_rms[4] = {0, 0, 0, 0};  // there, each output's residual rms (m): encoders 1, 2, deflections 1, 2
    double oe_corr_time[4] = {1, 1, 1, 1};  // and their correlation times (samples)
    int iterations;
    double solve_s;                // Ceres' solving time, both passes
    std::vector<std::vector<double>> correlation;
};

FitResult fit(const Signals &s, const double nominal[N_PARAMS], const FitOptions &o);

// the model's prediction of each channel's measured side at every sample
// (u_i for the axes, M x''_m's spring side for the payload), for plots
void predictions(const Signals &s, const double value[N_PARAMS], std::vector<double> out[3]);

}  // namespace tandem::calib
