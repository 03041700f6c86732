// tandem_calibrate LOG: fit the model.* parameters of the axes and the
// payload from what a bench records on its bus (a candump -l capture, or the
// TANDEM_CAN channel of a Tandem LCM log; see fit.hpp for the equations).
#include <algorithm>
#include <cmath>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "tandem_exit.h"
#include "fit.hpp"
#include "report.hpp"
#include "frames.hpp"
#include "series.hpp"
#include "param_file.hpp"

using namespace tandem::calib;

namespace {

void usage(FILE *o)
{
    std::fprintf(o,
                 "usage: tandem_calibrate LOG [options]\n"
                 "  Fits the springs' stiffness and viscous coefficients, the axes' effective masses and rail\n"
                 "  friction (viscous, Coulomb) and the payload mass from a recording of the bus: a candump -l\n"
                 "  capture, or a Tandem LCM log (its TANDEM_CAN channel; the plant's truth is never read).\n"
                 "  Record an excitation first: ./tandem hil run identify --log id.lcm\n"
                 "  --init FILE         nominal values (a parameter file, name,unit,value,...) for the rows it has;\n"
                 "                      the rest from the log's TANDEM_PARAMS, else params.csv's defaults\n"
                 "  --out FILE          write the identified model.* values as a parameter file (for --params)\n"
                 "  --json FILE         write the result as JSON ('-': on stdout, the table then on stderr)\n"
                 "  --series FILE       write the used samples, measured and modelled, as CSV (for plots)\n"
                 "  --regressors FILE   write every term of the equations at every sample, as CSV (to solve the\n"
                 "                      same residuals elsewhere: tandem_tools/bench/calibration.py)\n"
                 "  --cutoff HZ         the low-pass every term goes through (1-200, default 25)\n"
                 "  --max-rel-sigma X   a parameter whose 1 sigma exceeds X of its value (or of the smallest\n"
                 "                      magnitude of it that matters, the larger) is not given\n"
                 "                      (1e-6 to 10, default 0.25)\n"
                 "  --method ee|oe      ee (the default): the equations of motion in equation-error form, on\n"
                 "                      low-passed signals; oe: then integrated over windows from the motor\n"
                 "                      currents, the residuals on the encoders and deflection sensors (output\n"
                 "                      error; slower, and see docs/calibration.md for where it is biased)\n"
                 "  --window N          samples each output-error window spans (20-5000, default 250)\n"
                 "  --validate LOG2     check the fitted model on another recording (or '-': on this one, in\n"
                 "                      sample): per output the fit %% and whether its residuals are white and\n"
                 "                      uncorrelated with the input, the model integrated from the currents\n"
                 "  --check             fit nothing: check the nominal model (--init FILE, the log's\n"
                 "                      TANDEM_PARAMS) on the recording, or on --validate LOG2\n"
                 "  --threads N         Ceres' threads (1-64, default: this machine's cores, at most 4)\n"
                 "  --quiet             no progress lines\n"
                 "  Exit: 0 every parameter identified; 1 some not identified (named, no value given); 2 bad\n"
                 "  input, or a damaged recording (what could be read is fitted and written first).\n");
}

// a file written whole, or an InputError naming it
void written(std::ofstream &f, const std::string &path)
{
    f.flush();
    if (!f) {
        throw InputError("cannot write '" + path + "'");
    }
}

// the terms of both axes' equations and the payload's at every sample, with
// where each equation is used (ok1, ok2, okm)
void write_regressors(const Signals &s, const std::string &path)
{
    std::ofstream f(path);
    f.precision(17);
    f << "t,ok1,a1,d1,dd1,v1,s1,u1,ok2,a2,d2,dd2,v2,s2,u2,okm,am\n";
    for (size_t k = 0; k < s.t.size(); ++k) {
        f << s.t[k];
        for (int i = 0; i < 2; ++i) {
            f << "," << (int)s.axis_ok[i][k];
            for (const auto *x : {&s.a[i], &s.d[i], &s.dd[i], &s.v[i], &s.s[i], &s.u[i]}) {
                f << "," << (*x)[k];
            }
        }
        f << "," << (int)s.payload_ok[k] << "," << s.am[k] << "\n";
    }
    written(f, path);
}

std::map<std::string, double> schema_defaults()
{
    std::map<std::string, double> d;
    for (const auto &p : tandem_params_all) {
        d[p.name] = p.def;
    }
    return d;
}

// the rows of an --init file over nom; how many
int read_init(const std::string &path, std::map<std::string, double> &nom)
{
    std::vector<tandem::ParamRow> rows;
    try {
        rows = tandem::read_param_rows(path);
    } catch (const tandem::ParamFileError &e) {
        throw InputError("--init: " + e.message);
    }
    for (const tandem::ParamRow &r : rows) {
        if (!tandem::param_info(r.name)) {
            throw InputError(r.where + ": '" + r.name + "' is not a parameter of params.csv");
        }
        nom[r.name] = tandem::cli::parse_number(r.value, r.where, -1e12, 1e12);
    }
    return (int)rows.size();
}

// the JSON on stdout ('-') or into its file
void write_json(const nlohmann::json &j, const std::string &path)
{
    if (path == "-") {
        std::printf("%s\n", j.dump(1).c_str());
    } else {
        std::ofstream f(path);
        f << j.dump(1) << "\n";
        written(f, path);
    }
}

// another recording's signals, for a validation (its own nominal values are not read: the model is the fit's)
Signals load_signals(const std::string &log, const SignalOptions &so)
{
    const Recording rec = read_recording(log);
    const auto cyc = cycles_of(rec);
    if (cyc.size() < 2000) {
        throw InputError("'" + log + "' holds " + std::to_string(cyc.size()) + " control cycles only: too short to "
                         "check a model on");
    }
    return signals_of(cyc, so);
}

}  // namespace

int main(int argc, char **argv)
{
    if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
        usage(argc < 2 ? stderr : stdout);
        return argc < 2 ? TANDEM_EXIT_BAD_INPUT : TANDEM_EXIT_OK;
    }
    std::string log = argv[1], init, out, json, series, regressors, validate_log;
    SignalOptions so;
    FitOptions fo;
    fo.threads = (int)std::clamp(std::thread::hardware_concurrency(), 1u, 4u);
    bool quiet = false, check = false;
    try {
        tandem::cli::Args a(argc, argv, 2);
        while (!a.done()) {
            const std::string o = a.next();
            if (o == "--init") {
                init = a.value(o);
            } else if (o == "--out") {
                out = a.value(o);
            } else if (o == "--json") {
                json = a.value(o);
            } else if (o == "--series") {
                series = a.value(o);
            } else if (o == "--regressors") {
                regressors = a.value(o);
            } else if (o == "--cutoff") {
                so.cutoff_hz = a.number(o, 1, 200);
            } else if (o == "--max-rel-sigma") {
                fo.max_rel_sigma = a.number(o, 1e-6, 10);
            } else if (o == "--method") {
                const std::string m = a.value(o);
                if (m != "oe" && m != "ee") {
                    throw tandem::cli::UsageError{"--method takes ee or oe, not '" + m + "'"};
                }
                fo.method = m == "oe" ? FitOptions::OUTPUT_ERROR : FitOptions::EQUATION_ERROR;
            } else if (o == "--window") {
                fo.oe_window = (int)a.number(o, 20, 5000);
            } else if (o == "--threads") {
                fo.threads = (int)a.number(o, 1, 64);
            } else if (o == "--check") {
                check = true;
            } else if (o == "--validate") {
                validate_log = a.value(o);
            } else if (o == "--quiet") {
                quiet = true;
            } else {
                throw tandem::cli::UsageError{"unknown option '" + o + "'"};
            }
        }
    } catch (const tandem::cli::UsageError &e) {
        std::fprintf(stderr, "tandem_calibrate: %s\n", e.message.c_str());
        return TANDEM_EXIT_BAD_INPUT;
    }
    auto say = [&](const std::string &s) {
        if (!quiet) {
            std::fprintf(stderr, "calibrate: %s\n", s.c_str());
        }
    };
    try {
        say("reading " + log + " ...");
        const Recording rec = read_recording(log);
        std::map<std::string, double> nom = schema_defaults();
        std::string nominal_from = "params.csv's defaults";
        if (!rec.params.empty()) {
            for (const auto &kv : rec.params) {
                if (kv.first.rfind("model.", 0) == 0 || kv.first.rfind("ctl.", 0) == 0) {
                    nom[kv.first] = kv.second;
                }
            }
            nominal_from = "the log's TANDEM_PARAMS";
        }
        if (!init.empty()) {
            const int rows = read_init(init, nom);
            nominal_from = init + " (" + std::to_string(rows) + " rows), the rest from " + nominal_from;
        }
        // a nominal value outside params.csv's range (a damaged or edited TANDEM_PARAMS, an --init row) would
        // scale the fit into nonsense (a zero force per ampere "identifies" every parameter at 1e-19)
        for (const auto &kv : nom) {
            const tandem_param_info_t *info = tandem::param_info(kv.first);
            if (info && !(kv.second >= info->min && kv.second <= info->max)) {
                char why[200];
                std::snprintf(why, sizeof why, " = %g is outside params.csv's range [%g, %g]", kv.second, info->min,
                              info->max);
                throw InputError("the nominal " + kv.first + why + " (nominal values from " + nominal_from +
                                 "): nothing was fitted");
            }
        }
        Continuity cont;
        const auto cyc = cycles_of(rec, &cont);
        if (rec.truncated) {
            say("the log is damaged " + rec.damage + ": the " + std::to_string(rec.frames.size()) +
                " frames that could be read are used");
        }
        if (cyc.size() < 2000) {
            throw InputError("'" + log + "' holds " + std::to_string(cyc.size()) + " control cycles only" +
                             (rec.truncated ? " (it is truncated or corrupt)" : " (cut short, or truncated?)") +
                             ": a calibration needs seconds of an excitation");
        }
        char line[256];
        std::snprintf(line, sizeof line, "%zu frames (%s%s), %zu cycles; nominal values from %s", rec.frames.size(),
                      rec.kind.c_str(), rec.unreadable ? (", " + std::to_string(rec.unreadable) + " unreadable").c_str() : "",
                      cyc.size(), nominal_from.c_str());
        say(line);
        if (rec.foreign) {
            say(std::to_string(rec.foreign) + " frames that are none of Tandem's (extended ids, remote, error frames) "
                "skipped");
        }
        if (cont.syncs_lost || cont.out_of_place) {
            // a capture that lost frames: the cycles are found by their counters, not by where a SYNC fell
            std::snprintf(line, sizeof line,
                          "the recording lost %ld SYNC frames in %ld places: %ld of those cycles rebuilt from their "
                          "frames' alive counters, %ld lost whole (the samples that lean on them are left out); "
                          "%ld frames that belong to no cycle near them skipped",
                          cont.syncs_lost, cont.gaps, cont.syncs_lost - cont.cycles_lost, cont.cycles_lost,
                          cont.out_of_place);
            std::fprintf(stderr, "calibrate: %s\n", line);  // said even with --quiet: the data is not whole
        }
        so.m_per_count = nom["model.enc_m_per_count"];
        so.force_per_amp = nom["model.force_per_amp"];
        so.contact_defl = nom["ctl.contact_defl"];
        const Signals sig = signals_of(cyc, so);
        double nominal[N_PARAMS];
        for (int p = 0; p < N_PARAMS; ++p) {
            nominal[p] = nom[param_key(p)];
        }
        if (check) {  // no fit: the nominal model checked on the recording
            const std::string on = validate_log.empty() || validate_log == "-" ? log : validate_log;
            const Validation v = validate(on == log ? sig : load_signals(on, so), nominal, fo);
            FILE *tab = json == "-" ? stderr : stdout;
            print_validation(tab, v, on + " (the model from " + nominal_from + ")");
            if (!json.empty()) {
                nlohmann::json j;
                j["log"] = log;
                j["nominal_from"] = nominal_from;
                j["validation"] = validation_json(v, on);
                write_json(j, json);
            }
            return v.windows ? TANDEM_EXIT_OK : TANDEM_EXIT_FAILED;
        }
        say("fitting on Ceres (two passes: the channels' noise, then whitened with a Huber loss) ...");
        const auto t_fit = std::chrono::steady_clock::now();
        const FitResult r = fit(sig, nominal, fo);
        const double fit_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_fit).count();
        if (!regressors.empty()) {
            write_regressors(sig, regressors);
        }
        std::snprintf(line, sizeof line, "samples used: axis 1 %ld, axis 2 %ld, payload %ld; %d iterations in %.3f s",
                      r.samples[0], r.samples[1], r.samples[2], r.iterations, r.solve_s);
        say(line);
        // the table (on stderr when the JSON goes to stdout)
        FILE *tab = json == "-" ? stderr : stdout;
        const bool all = print_table(tab, r, fo);
        nlohmann::json vj;
        if (!validate_log.empty()) {
            const bool self = validate_log == "-";
            const std::string on = self ? log + " (the fitted recording: in sample)" : validate_log;
            say("checking the model on " + on + " ...");
            double model[N_PARAMS];
            for (int p = 0; p < N_PARAMS; ++p) {
                model[p] = r.identified[p] ? r.value[p] : r.nominal[p];
            }
            const Validation v = validate(self ? sig : load_signals(validate_log, so), model, fo);
            print_validation(tab, v, on);
            vj = validation_json(v, on);
        }
        if (!json.empty()) {
            nlohmann::json j;
            j["log"] = log;
            j["nominal_from"] = nominal_from;
            j.update(fit_json(r, fo));
            j["fit_s"] = fit_s;  // building the problem, both passes and the covariance
            if (!vj.is_null()) {
                j["validation"] = vj;
            }
            j["continuity"] = {{"syncs_lost", cont.syncs_lost}, {"cycles_lost_whole", cont.cycles_lost},
                               {"gaps", cont.gaps}, {"frames_out_of_place", cont.out_of_place}};
            write_json(j, json);
        }
        if (!out.empty()) {
            std::ofstream f(out);
            f << "# tandem_calibrate " << log << ": the identified model.* values (1 sigma in the description)\n";
            f << "name,unit,default,min,max,description\n";
            for (int p = 0; p < N_PARAMS; ++p) {
                const tandem_param_info_t *in = tandem::param_info(param_key(p));
                if (r.identified[p] && in) {
                    char row[256];
                    std::snprintf(row, sizeof row, "%s,%s,%.6g,%g,%g,calibrated (1 sigma %.3g)\n", in->name, in->unit,
                                  r.value[p], in->min, in->max, r.sigma[p]);
                    f << row;
                }
            }
            written(f, out);
            say("wrote " + out + (all ? "" : " (the identified parameters only)"));
        }
        if (!series.empty()) {
            std::vector<double> pred[3];
            predictions(sig, r.value, pred);
            std::ofstream f(series);
            f << "t,u1,model1,u2,model2,payload,model_payload\n";
            for (size_t k = 0; k < sig.t.size(); ++k) {
                auto cell = [&](bool ok, double v) { return ok ? std::to_string(v) : std::string(); };
                f << sig.t[k] << "," << cell(sig.axis_ok[0][k], sig.u[0][k]) << "," << cell(sig.axis_ok[0][k], pred[0][k])
                  << "," << cell(sig.axis_ok[1][k], sig.u[1][k]) << "," << cell(sig.axis_ok[1][k], pred[1][k]) << ","
                  << cell(sig.payload_ok[k], r.value[M] * sig.am[k]) << "," << cell(sig.payload_ok[k], pred[2][k]) << "\n";
            }
            written(f, series);
        }
        if (rec.truncated || rec.unreadable) {
            // the result above stands, but it is not that of the whole recording: say so last, and exit 2
            const std::string what = rec.truncated ? rec.damage
                                                   : std::to_string(rec.unreadable) +
                                                         (rec.kind == "lcm" ? " unreadable frames" : " unreadable lines");
            std::fprintf(stderr, "tandem_calibrate: '%s' is damaged (%s): the fit used what could be read%s\n",
                         log.c_str(), what.c_str(), all ? "" : ", and some parameters were not identified (above)");
            return TANDEM_EXIT_BAD_INPUT;
        }
        return all ? TANDEM_EXIT_OK : TANDEM_EXIT_FAILED;
    } catch (const InputError &e) {
        std::fprintf(stderr, "tandem_calibrate: %s\n", e.what());
        return TANDEM_EXIT_BAD_INPUT;
    } catch (const tandem::cli::UsageError &e) {
        std::fprintf(stderr, "tandem_calibrate: %s\n", e.message.c_str());
        return TANDEM_EXIT_BAD_INPUT;
    }
}
