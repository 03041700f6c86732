// tandem_planar run sim1|sim2|sim3|sim4: the thesis's planar two-arm
// simulation (3.7) as Sim I (vibration), II (transport), III (disturbed
// transport) and IV (step force), its figures held against the designed
// error system (eq. 3-39/3-40) and the set compliance F / (M K_pmd).
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli.hpp"
#include "tandem_exit.h"
#include "planar_sim.hpp"
#include "response.hpp"

using namespace tandem::planar_sim;
using nlohmann::json;
namespace theory = tandem::theory;

namespace {

const char *kDir[3] = {"x", "y", "phi"};
const double kDt = 1e-3;  // the record's sample period

std::vector<double> comp(const std::vector<Vector3d> &v, int k)
{
    std::vector<double> o;
    for (auto &x : v) {
        o.push_back(x(k));
    }
    return o;
}

std::string fmt(double v)
{
    char b[64];
    std::snprintf(b, sizeof b, "%.9g", v);
    return b;
}

void write_csv(const std::string &path, const Record &r)
{
    std::ofstream f(path);
    f << "t,ex,ey,ephi,e1x,e1y,e1phi,e2x,e2y,e2phi,xmd,ymd,phimd,xm,ym,phim,dex,dey,dephi,de1x,de1y,de1phi,de2x,de2y,"
         "de2phi,x1,x2,d1x,d1y,d1phi,d2x,d2y,d2phi\n";
    for (size_t k = 0; k < r.t.size(); ++k) {
        f << fmt(r.t[k]);
        for (const Vector3d *v : {&r.e_obj[k], &r.e_arm[0][k], &r.e_arm[1][k], &r.xmd[k], &r.xm[k], &r.de_obj[k],
                                  &r.de_arm[0][k], &r.de_arm[1][k]}) {
            f << "," << fmt((*v)(0)) << "," << fmt((*v)(1)) << "," << fmt((*v)(2));
        }
        f << "," << fmt(r.x[0][k](0)) << "," << fmt(r.x[1][k](0));
        for (int i = 0; i < 2; ++i) {
            f << "," << fmt(r.defl[i][k](0)) << "," << fmt(r.defl[i][k](1)) << "," << fmt(r.defl[i][k](2));
        }
        f << "\n";
    }
}

// the designed error system (3-39 with 3-40) from the law's own errors and
// rates at t = 0 (x'_id(0) is not zero: the deflected springs accelerate the
// object at once), A along the recorded object angle
std::vector<theory::ErrorState> designed(const Config &c, Sim &s, const State &s0, const Record &r, int n)
{
    Outputs o0;
    s.control(s0, 0.0, o0);
    theory::ErrorSystem sys{c.M, c.kpmd, c.kvmd, {c.kpd, c.kpd}, {c.kvd, c.kvd}, {c.K[0], c.K[1]}};
    theory::ErrorState x0{o0.e_obj, o0.de_obj, {o0.xd[0] - o0.x[0], o0.xd[1] - o0.x[1]}, {o0.de_arm[0], o0.de_arm[1]}};
    return theory::simulate(sys, x0, kDt, n, [&](int k) -> Eigen::MatrixXd { return tandem::narm::planar_A(r.phi[k]); });
}

// Sim I, II, III: settling per direction against the designed system, tracking
bool run_motion(const std::string &sim, const std::string &csv, json &dirs, std::string &lines)
{
    const Vector3d target(0.05, 0.3 * std::sqrt(2.0), 0.0); /* Table 3.4: (0.05, 0.424, 0) */
    const Vector3d disturbance(0.01, 0.01, 0.1);              /* Table 3.5 */
    const Vector3d distance(0.1, 0.1, 0.3);                    /* Table 3.6 */
    Config c = table_config(false);
    Target tg;
    if (sim == "sim1") {
        tg.hold(target);
    } else {
        tg.move(target, distance, 1.0, 0.2);
    }
    Sim s(c, tg);
    const bool disturbed = sim != "sim2";
    const State s0 = initial_state(disturbed ? Vector3d(target + disturbance) : target);
    Record r = run(s, s0, sim == "sim1" ? 0.4 : 1.5);
    if (!csv.empty()) {
        write_csv(csv + "/" + sim + ".csv", r);
    }
    const int n = sim == "sim1" ? (int)r.t.size() : 400;
    const auto des = disturbed ? designed(c, s, s0, r, n) : std::vector<theory::ErrorState>{};
    bool passed = true;
    for (int k = 0; k < 3; ++k) {
        json d;
        if (disturbed) {
            auto head = [&](const std::vector<Vector3d> &v) {
                std::vector<double> c = comp(v, k);
                c.resize(n);
                return c;
            };
            auto settle = [](const std::vector<double> &v) { return theory::settling_time(v, kDt); };
            const double os = settle(head(r.e_obj)), os_exp = settle(theory::component(des, -1, k));
            const double as = std::max(settle(head(r.e_arm[0])), settle(head(r.e_arm[1])));
            const double as_exp = std::max(settle(theory::component(des, 0, k)), settle(theory::component(des, 1, k)));
            const double plotted0 = -r.e_arm[0][0](k); /* Fig. 3.20 plots x_i - x_id */
            d["object_settle_s"] = os;
            d["expected_object_settle_s"] = os_exp;
            d["arm_settle_s"] = as;
            d["expected_arm_settle_s"] = as_exp;
            d["arm_initial_error_as_plotted"] = plotted0;
            const bool ok = std::fabs(os - os_exp) <= 0.03 * os_exp && std::fabs(as - as_exp) <= 0.03 * as_exp;
            const bool sign_ok = k == 0 ? plotted0 > 0 : plotted0 < 0;
            passed = passed && ok && (sim == "sim3" || sign_ok);
            char b[256];
            std::snprintf(b, sizeof b,
                          "  %-3s object settles %.1f ms (designed %.1f), arms %.1f ms (designed %.1f), "
                          "arm initial error as plotted %+.4f%s\n",
                          kDir[k], os * 1e3, os_exp * 1e3, as * 1e3, as_exp * 1e3, plotted0, ok ? "" : "  FAIL");
            lines += b;
        }
        if (sim != "sim1") {
            double mx = 0;
            const size_t from = sim == "sim3" ? 400 : 0; /* Sim III: after the disturbance has settled */
            for (size_t i = from; i < r.t.size(); ++i) {
                mx = std::max(mx, std::fabs(r.e_obj[i](k)));
            }
            d["max_tracking_error"] = mx;
            const bool ok = sim == "sim3" || mx < 1e-5;
            passed = passed && ok;
            char b[160];
            std::snprintf(b, sizeof b, "  %-3s max tracking error %.3g%s%s\n", kDir[k], mx,
                          sim == "sim3" ? " (after 0.4 s)" : "", ok ? "" : "  FAIL (>= 1e-5)");
            lines += b;
        }
        dirs[kDir[k]] = d;
    }
    return passed;
}

// Sim IV: one run per direction, the steady deviation and spring deflections
bool run_step_force(const std::string &csv, json &dirs, std::string &lines)
{
    const Vector3d target(0.05, 0.3 * std::sqrt(2.0), 0.0);
    const Vector3d force(10, 10, 0.1); /* Fig. 3.30 */
    Config c = table_config(true);
    bool passed = true;
    for (int k = 0; k < 3; ++k) {
        Target tg;
        tg.hold(target);
        Sim s(c, tg);
        Vector3d f = Vector3d::Zero();
        f(k) = force(k);
        Record r = run(s, initial_state(target), 1.5, 0.1, f);
        if (!csv.empty()) {
            write_csv(csv + "/sim4_" + kDir[k] + ".csv", r);
        }
        const double dev = r.xm.back()(k) - target(k);
        const double dev_exp = f(k) / (c.M(k, k) * c.kpmd(k, k)); /* F / (M K_pmd) */
        const double d1 = r.defl[0].back()(k), d2 = r.defl[1].back()(k);
        /* each arm carries half: (F/2) / K_i in the object frame, pulled toward the force */
        const double d_exp = -0.5 * f(k) / c.K[0](k, k);
        const bool ok = std::fabs(dev - dev_exp) <= 0.01 * std::fabs(dev_exp) &&
                        std::fabs(d1 - d_exp) <= 0.01 * std::fabs(d_exp) && std::fabs(d2 - d_exp) <= 0.01 * std::fabs(d_exp);
        passed = passed && ok;
        json d = {{"steady_deviation", dev},
                  {"expected_deviation", dev_exp},
                  {"spring_deflection", {d1, d2}},
                  {"expected_spring_deflection", d_exp}};
        if (k == 2) {
            d["expected_deviation_with_1.25e-3"] = f(k) / (1.25e-3 * c.kpmd(k, k));
        }
        dirs[kDir[k]] = d;
        char b[256];
        std::snprintf(b, sizeof b,
                      "  %-3s steady deviation %.5g (F/(M K_pmd) = %.5g), spring deflections %.5g / %.5g (expected %.5g)%s\n",
                      kDir[k], dev, dev_exp, d1, d2, d_exp, ok ? "" : "  FAIL");
        lines += b;
    }
    lines += "  (phi: with Fig. 3.30's 0.625 N m/rad, i.e. I = 1.25e-3, the deviation would be 0.16 rad)\n";
    return passed;
}

void usage(FILE *o)
{
    std::fprintf(o, "usage: tandem_planar run sim1|sim2|sim3|sim4 [--json FILE|-] [--csv DIR]\n"
                    "  The thesis's planar two-arm simulation (3.7): Sim I vibration, II transport,\n"
                    "  III disturbed transport, IV step force; figures against the designed error system.\n");
}

}  // namespace

int main(int argc, char **argv)
{
    if (argc >= 2 && (std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h")) {
        usage(stdout);
        return TANDEM_EXIT_OK;
    }
    try {
        if (argc < 3 || std::string(argv[1]) != "run") {
            usage(stderr);
            return TANDEM_EXIT_BAD_INPUT;
        }
        const std::string sim = argv[2];
        std::string report, csv;
        tandem::cli::Args a(argc, argv, 3);
        while (!a.done()) {
            const std::string o = a.next();
            if (o == "--report" || o == "--json") {
                report = a.value(o);
            } else if (o == "--csv") {
                csv = a.value(o);
            } else {
                throw tandem::cli::UsageError{"unknown argument '" + o + "'"};
            }
        }
        if (sim != "sim1" && sim != "sim2" && sim != "sim3" && sim != "sim4") {
            throw tandem::cli::UsageError{"unknown simulation '" + sim + "' (sim1, sim2, sim3 or sim4)"};
        }
        json dirs = json::object();
        std::string lines;
        const bool passed = sim == "sim4" ? run_step_force(csv, dirs, lines) : run_motion(sim, csv, dirs, lines);
        // --json -: the report on stdout, the text on stderr
        std::fprintf(report == "-" ? stderr : stdout, "%s: %s\n%s", sim.c_str(), passed ? "PASSED" : "FAILED",
                     lines.c_str());
        const json j{{"simulation", sim}, {"directions", dirs}, {"passed", passed}};
        if (report == "-") {
            std::printf("%s\n", j.dump(1).c_str());
        } else if (!report.empty() && !tandem::cli::write_whole(report, j.dump(1) + "\n")) {
            std::fprintf(stderr, "tandem_planar: cannot write the report '%s' (%s)\n", report.c_str(), std::strerror(errno));
            return TANDEM_EXIT_BROKE;
        }
        if (!tandem::cli::stdout_flushed()) {
            std::fprintf(stderr, "tandem_planar: the output did not all reach stdout (%s)\n", std::strerror(errno));
            return TANDEM_EXIT_BROKE;
        }
        return passed ? TANDEM_EXIT_OK : TANDEM_EXIT_FAILED;
    } catch (const tandem::cli::UsageError &e) {
        std::fprintf(stderr, "tandem_planar: %s\n", e.message.c_str());
        return TANDEM_EXIT_BAD_INPUT;
    }
}
