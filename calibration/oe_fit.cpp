// oe_fit.cpp - the output-error fit's driver (oe.hpp): its solves from the
// equation-error values, the windows the model does not follow dropped, the
// outputs reweighted, and its normal matrix for the judge.
#include <algorithm>
#include <chrono>
#include <cmath>

#include "oe.hpp"
#include "stats.hpp"

namespace tandem::calib {

namespace {
// A first solve whose median window the model follows no closer than this
// many times the sensors' noise (a fit that follows: 0.6-0.8) sits in a wrong
// minimum: 1 in 8 transport logs of a testbed 25 % off nominal did so from the
// equation-error values, every window 9-60 times the noise.
constexpr double kLost = 3;

// the windows' starts solved on the parameters held, then everything together
ceres::Solver::Summary solve_from(ceres::Problem &problem, const ceres::Solver::Options &so, SystemOe &oe, double *q,
                                  int &iterations)
{
    ceres::Solver::Summary sum;
    problem.SetParameterBlockConstant(q);
    problem.SetParameterBlockConstant(&oe.do2);
    ceres::Solve(so, &problem, &sum);
    iterations += (int)sum.iterations.size();
    problem.SetParameterBlockVariable(q);
    problem.SetParameterBlockVariable(&oe.do2);
    ceres::Solve(so, &problem, &sum);
    iterations += (int)sum.iterations.size();
    return sum;
}
}  // namespace

// The model in output-error form (oe.hpp), from the equation-error values.
// Two solves, the second weighted by each output's residual rms from the
// first; a third with the bounds only where a parameter came out negative.
// Where the recording has windows, q0, the values, the unbounded minimum and
// JtJ become its.
void output_error(FitResult &res, const Signals &s, const FitOptions &o, double q0[N_PARAMS], Eigen::MatrixXd &JtJ)
{
    const auto t0 = std::chrono::steady_clock::now();
    ceres::Problem::Options po;
    ceres::Problem problem(po);
    double q[N_PARAMS];
    std::copy(q0, q0 + N_PARAMS, q);
    SystemOe oe = system_windows(s, o.oe_window, o.current_bw_hz);
    if (oe.start.empty()) {
        return;
    }
    add_system_oe(problem, oe, s, q, res.scale);
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::IsSparseLinearAlgebraLibraryTypeAvailable(so.sparse_linear_algebra_library_type)
                                ? ceres::SPARSE_SCHUR
                                : ceres::DENSE_SCHUR;  // the windows' starts eliminated first
    so.num_threads = o.threads;
    so.logging_type = ceres::SILENT;
    so.max_num_iterations = 200;
    so.function_tolerance = 1e-10;
    so.parameter_tolerance = 1e-10;
    double free[N_PARAMS];
    std::vector<double> r[kOeOutputs];
    const auto dz0 = oe.dz;
    const double do20 = oe.do2;
    ceres::Solver::Summary sum = solve_from(problem, so, oe, q, res.iterations);
    if (sum.IsSolutionUsable() && median_window_score(problem, oe) > kLost) {
        // again from the nominal model (each parameter at its scale), the better kept
        double q1[N_PARAMS];
        std::copy(q, q + N_PARAMS, q1);
        const auto dz1 = oe.dz;
        const double do21 = oe.do2;
        std::fill(q, q + N_PARAMS, 1.0);
        std::copy(dz0.begin(), dz0.end(), oe.dz.begin());  // in place: the blocks point into it
        oe.do2 = do20;
        const ceres::Solver::Summary again = solve_from(problem, so, oe, q, res.iterations);
        res.oe_restarted = true;
        if (again.IsSolutionUsable() && again.final_cost < sum.final_cost) {
            sum = again;
        } else {
            std::copy(q1, q1 + N_PARAMS, q);
            std::copy(dz1.begin(), dz1.end(), oe.dz.begin());
            oe.do2 = do21;
        }
    }
    for (int pass = 0; pass < 3; ++pass) {
        if (pass == 2) {
            if (std::none_of(q, q + N_PARAMS, [](double v) { return v < 0; })) {
                break;
            }
            for (int j = 0; j < N_PARAMS; ++j) {
                problem.SetParameterLowerBound(q, j, 0.0);
                q[j] = std::max(q[j], 0.0);
            }
        }
        if (pass > 0) {
            ceres::Solve(so, &problem, &sum);
            res.iterations += (int)sum.iterations.size();
        }
        if (!sum.IsSolutionUsable()) {
            return;  // the equation-error result stands
        }
        if (pass < 2) {
            std::copy(q, q + N_PARAMS, free);
            if (pass == 0) {
                res.oe_dropped = drop_outlying_windows(problem, oe);
            }
            system_oe_residuals(problem, oe, r);
            for (int c = 0; c < kOeOutputs; ++c) {
                oe.sigma[c] = rms(r[c]) > 0 ? rms(r[c]) : oe.sigma[c];
            }
        }
    }
    system_oe_residuals(problem, oe, r);
    double tau[kOeOutputs];  // each output's residuals' correlation time
    for (int c = 0; c < kOeOutputs; ++c) {
        res.oe_rms[c] = oe.sigma[c];
        tau[c] = std::max(1.0, corr_time(r[c]));
        res.oe_corr_time[c] = tau[c];
    }
    res.solve_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::copy(q, q + N_PARAMS, q0);
    for (int p = 0; p < N_PARAMS; ++p) {
        res.value[p] = q0[p] * res.scale[p];
        res.free[p] = free[p] * res.scale[p];
    }
    res.oe_windows = (long)oe.blocks.size();
    BlockMap map;
    map.global = {q, &oe.do2};
    map.param = {{}, {-1}};
    for (int p = 0; p < N_PARAMS; ++p) {
        map.param[0].push_back(p);
    }
    for (size_t w = 0; w < oe.dz.size(); ++w) {
        if (oe.live[w]) {
            map.local.push_back(oe.dz[w].data());
        }
    }
    map.local_size = 6;
    // One correlation time for every output, the largest (the encoders'
    // quantisation error, correlated over about 10 samples where the arms
    // creep): measured over 5 testbeds x 3 seeds of identify, the truth lies
    // inside +-2 sigma for 156 of 165 values with it, 140 with each output's
    // own (the deflections' residuals are white, and what the model still
    // lacks then shows as bias beyond the 1 sigma).
    const double worst = *std::max_element(tau, tau + kOeOutputs);
    JtJ = normal_matrix(problem, map, [worst](ceres::ResidualBlockId, int) { return worst; });
}

}  // namespace tandem::calib
