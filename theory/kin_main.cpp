// tandem_kin analyze FILE [--json FILE|-]: the chapter-2 analysis of two arms holding
// one object: rigid and elastic spaces of each tip (2.2.3, threshold from the
// deflection the actuators' limits can make), the shared elastic dimension,
// the closed chain's DOF (eq. 2-11 and the Jacobian method 2-12..2-20), a set
// of representative joints, the object's mobility (2-23) and conditions (1) (2)
// of 2.3.5.
//
// FILE (JSON):
// { "task": "planar" | "spatial",
//   "reference_deflection": 0.001,          metres (or rad) an elastic direction must reach
//   "object": {"mass": 1.0, "gravity": [0, -9.81, 0]},
//   "arms": [ { "name": "left",
//               "links": [0.3, 0.3, 0.05], "base": [0, 0], "hand_offset": 0,    (planar)
//               "dh": [[a, alpha, d, offset], ...], "base": [x, y, z],             (spatial)
//               "joints": [...], "effort_limits": [...],
//               "stiffness": [[...], ...] } , {...} ] }   stiffness in the object frame
#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "tandem_exit.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

#include "narm.hpp"
#include "planar.hpp"

using json = nlohmann::json;
using namespace tandem::narm;

namespace {

struct Bad {
    std::string field, why;
};

const json &need(const json &j, const std::string &key, const std::string &where)
{
    if (!j.is_object() || !j.contains(key)) {
        throw Bad{where + key, "missing"};
    }
    return j.at(key);
}

std::vector<double> numbers(const json &j, const std::string &where, size_t want = 0)
{
    if (!j.is_array()) {
        throw Bad{where, "must be a list of numbers"};
    }
    std::vector<double> v;
    for (auto &x : j) {
        if (!x.is_number()) {
            throw Bad{where, "must be a list of numbers"};
        }
        v.push_back(x.get<double>());
    }
    if (want && v.size() != want) {
        throw Bad{where, "needs " + std::to_string(want) + " numbers, has " + std::to_string(v.size())};
    }
    return v;
}

MatX matrix(const json &j, int n, const std::string &where)
{
    if (!j.is_array() || (int)j.size() != n) {
        throw Bad{where, "must be " + std::to_string(n) + "x" + std::to_string(n)};
    }
    MatX K(n, n);
    for (int r = 0; r < n; ++r) {
        auto row = numbers(j[r], where + "[" + std::to_string(r) + "]", n);
        for (int c = 0; c < n; ++c) {
            K(r, c) = row[c];
        }
    }
    return K;
}

struct Arm {
    std::string name;
    MatX J, K;
    VecX limits;
    Split split;
};

Arm load_arm(const json &a, int i, int D, double delta)
{
    const std::string w = "arms[" + std::to_string(i) + "].";
    Arm arm;
    arm.name = a.contains("name") && a["name"].is_string() ? a["name"].get<std::string>() : "arm" + std::to_string(i + 1);
    auto q = numbers(need(a, "joints", w), w + "joints");
    VecX qv = Eigen::Map<VecX>(q.data(), (Eigen::Index)q.size());
    if (D == 3) {
        auto L = numbers(need(a, "links", w), w + "links");
        if (L.size() != q.size()) {
            throw Bad{w + "joints", "has " + std::to_string(q.size()) + " values for " + std::to_string(L.size()) + " links"};
        }
        std::vector<PlanarLink> links;
        for (double l : L) {
            links.push_back({l, l / 2, 1, 0});
        }
        auto b = a.contains("base") ? numbers(a["base"], w + "base", 2) : std::vector<double>{0, 0};
        double off = a.contains("hand_offset") ? a["hand_offset"].get<double>() : 0;
        PlanarArm pa(links, {b[0], b[1]}, off);
        arm.J = pa.jacobian(qv);
    } else {
        const json &dh = need(a, "dh", w);
        if (!dh.is_array() || dh.size() != q.size()) {
            throw Bad{w + "dh", "needs one [a, alpha, d, offset] row per joint"};
        }
        SpatialArm sa;
        for (size_t k = 0; k < dh.size(); ++k) {
            auto r = numbers(dh[k], w + "dh[" + std::to_string(k) + "]", 4);
            sa.dh.push_back({r[0], r[1], r[2], r[3]});
        }
        auto b = a.contains("base") ? numbers(a["base"], w + "base", 3) : std::vector<double>{0, 0, 0};
        sa.base.translation() = Eigen::Vector3d(b[0], b[1], b[2]);
        arm.J = sa.jacobian(qv);
    }
    auto lim = numbers(need(a, "effort_limits", w), w + "effort_limits", q.size());
    arm.limits = Eigen::Map<VecX>(lim.data(), (Eigen::Index)lim.size());
    for (int k = 0; k < arm.limits.size(); ++k) {
        if (!(arm.limits(k) > 0)) {
            throw Bad{w + "effort_limits", "must be positive"};
        }
    }
    arm.K = matrix(need(a, "stiffness", w), D, w + "stiffness");
    if ((arm.K - arm.K.transpose()).norm() > 1e-9 * std::max(1.0, arm.K.norm())) {
        throw Bad{w + "stiffness", "is not symmetric"};
    }
    Eigen::SelfAdjointEigenSolver<MatX> es(arm.K);
    if (es.eigenvalues().minCoeff() <= 0) {
        throw Bad{w + "stiffness", "is not positive definite (smallest eigenvalue " +
                                       std::to_string(es.eigenvalues().minCoeff()) + ")"};
    }
    // tau = J^T F: the force a direction can get is limited by the joint efforts
    arm.split = split_stiffness(arm.K, arm.J, arm.limits, delta);
    return arm;
}

json vec(const VecX &v)
{
    json j = json::array();
    for (int i = 0; i < v.size(); ++i) {
        j.push_back(v(i));
    }
    return j;
}

}  // namespace

int main(int argc, char **argv)
{
    if (argc < 3 || std::string(argv[1]) != "analyze") {
        std::fprintf(argc >= 2 && std::string(argv[1]) == "--help" ? stdout : stderr,
                     "usage: tandem_kin analyze FILE.json [--json FILE|-]\n"
                     "  Chapter-2 analysis of two arms with elastic tips holding one object.\n"
                     "  --json FILE|-  the analysis as JSON into FILE, or on stdout instead of the text (-)\n");
        return argc >= 2 && std::string(argv[1]) == "--help" ? TANDEM_EXIT_OK : TANDEM_EXIT_BAD_INPUT;
    }
    const std::string path = argv[2];
    std::string json_path;  // --json FILE|-
    try {
        tandem::cli::Args a(argc, argv, 3);
        while (!a.done()) {
            const std::string o = a.next();
            if (o != "--json") {
                throw tandem::cli::UsageError{"unknown argument '" + o + "'"};
            }
            json_path = a.value(o);
        }
    } catch (const tandem::cli::UsageError &e) {
        std::fprintf(stderr, "tandem_kin: %s\n", e.message.c_str());
        return TANDEM_EXIT_BAD_INPUT;
    }
    json in;
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) {
        std::fprintf(stderr, "tandem_kin: '%s' is a folder: give a JSON file (examples/kin/)\n", path.c_str());
        return TANDEM_EXIT_BAD_INPUT;
    }
    try {
        std::ifstream f(path);
        if (!f) {
            std::fprintf(stderr, "tandem_kin: cannot read '%s'\n", path.c_str());
            return TANDEM_EXIT_BAD_INPUT;
        }
        in = json::parse(f);
    } catch (const json::exception &e) {
        std::fprintf(stderr, "tandem_kin: '%s' is not JSON: %s\n", path.c_str(), e.what());
        return TANDEM_EXIT_BAD_INPUT;
    }
    try {
        const json &task = need(in, "task", "");
        if (!task.is_string() || (task != "planar" && task != "spatial")) {
            throw Bad{"task", "must be \"planar\" or \"spatial\""};
        }
        const int D = task == "planar" ? 3 : 6;
        const double delta = in.contains("reference_deflection") ? in["reference_deflection"].get<double>() : 1e-3;
        if (!(delta > 0) || !std::isfinite(delta)) {
            throw Bad{"reference_deflection", "must be a positive number of metres (or radians)"};
        }
        const json &arms = need(in, "arms", "");
        if (!arms.is_array() || arms.size() != 2) {
            throw Bad{"arms", "must list exactly two arms"};
        }
        Arm a1 = load_arm(arms[0], 0, D, delta), a2 = load_arm(arms[1], 1, D, delta);
        if (a1.name == a2.name) {
            // the report keys its figures by arm name: one name for both would keep one arm's
            throw Bad{"arms", "both arms are named '" + a1.name + "': give each its own name"};
        }
        ClosedChain c = analyse_chain(a1.J, a2.J, a1.split, a2.split, a1.K, a2.K);
        Mobility mob = mobility_conditions(a1.J, a2.J, a1.split, a2.split);
        // joint names for the representative set
        std::vector<std::string> names;
        for (int k = 0; k < c.m; ++k) {
            names.push_back(a1.name + ".q" + std::to_string(k + 1));
        }
        for (int k = 0; k < c.me; ++k) {
            names.push_back(a1.name + ".spring" + std::to_string(k + 1));
        }
        for (int k = 0; k < c.n; ++k) {
            names.push_back(a2.name + ".q" + std::to_string(k + 1));
        }
        for (int k = 0; k < c.ne; ++k) {
            names.push_back(a2.name + ".spring" + std::to_string(k + 1));
        }
        json out;
        out["task_dim"] = D;
        for (const Arm *a : {&a1, &a2}) {
            json s;
            s["eigenvalues"] = vec(a->split.eigenvalues);
            s["reach"] = vec(a->split.reach);
            s["elastic_dim"] = a->split.elastic_dim();
            s["rigid_dim"] = (int)a->split.Vr.cols();
            json basis = json::array();
            for (int k = 0; k < a->split.Vf.cols(); ++k) {
                basis.push_back(vec(a->split.Vf.col(k)));
            }
            s["elastic_basis"] = basis;
            out["arms"][a->name] = s;
        }
        out["shared_elastic_dim"] = c.p_e;
        // the count of eq. 2-11 holds for spatial chains; the Jacobian method always
        out["dof"] = c.dof;
        if (D == 6) {
            out["dof_by_count"] = dof_by_count(c.m, c.me, c.n, c.ne, c.p_e);
        }
        json rep = json::array();
        for (int k : c.representative) {
            rep.push_back(names[k]);
        }
        out["representative_joints"] = rep;
        out["object_mobility"] = c.mobility;
        out["moves_in_every_direction"] = c.mobility == D;
        out["condition1"] = {{a1.name, mob.cond1_arm1}, {a2.name, mob.cond1_arm2}};
        out["condition2"] = mob.cond2;
        out["arm_dof_with_springs"] = {{a1.name, c.m + c.me}, {a2.name, c.n + c.ne}};
        std::string why;
        if (c.mobility < D) {
            if (!mob.cond1_arm1 || !mob.cond1_arm2) {
                why = "condition (1) fails: an arm's joints and equivalent joints do not span the task space";
            } else if (!mob.cond2) {
                why = "condition (2) fails: the springs share " + std::to_string(c.p_e) +
                      " elastic direction(s), and force balance takes that many freedoms";
            } else {
                why = "the chain is singular at this pose";
            }
            out["why_not"] = why;
        }
        if (json_path == "-") {
            std::cout << out.dump(2) << "\n" << std::flush;
            if (!std::cout || !tandem::cli::stdout_flushed()) {
                std::fprintf(stderr, "tandem_kin: the output did not all reach stdout (%s)\n", std::strerror(errno));
                return TANDEM_EXIT_BROKE;
            }
            return TANDEM_EXIT_OK;
        }
        if (!json_path.empty() && !tandem::cli::write_whole(json_path, out.dump(2) + "\n")) {
            std::fprintf(stderr, "tandem_kin: cannot write '%s' (%s)\n", json_path.c_str(), std::strerror(errno));
            return TANDEM_EXIT_BROKE;
        }
        std::printf("task space: %s (%d-D), reference deflection %g\n", D == 3 ? "planar" : "spatial", D, delta);
        for (const Arm *a : {&a1, &a2}) {
            std::printf("%s: %d elastic, %d rigid direction(s)\n", a->name.c_str(), a->split.elastic_dim(),
                        (int)a->split.Vr.cols());
            for (int k = 0; k < a->split.eigenvalues.size(); ++k) {
                std::printf("  stiffness %-12.4g reach %-12.4g %s\n", a->split.eigenvalues(k), a->split.reach(k),
                            a->split.reach(k) >= delta ? "elastic" : "rigid");
            }
        }
        std::printf("shared elastic dimension p_e = %d\n", c.p_e);
        std::printf("closed-loop DOF = %d", c.dof);
        if (D == 6) {
            std::printf(" (eq. 2-11 count: %d)", dof_by_count(c.m, c.me, c.n, c.ne, c.p_e));
        }
        std::printf("\nrepresentative joints:");
        for (int k : c.representative) {
            std::printf(" %s", names[k].c_str());
        }
        std::printf("\nobject mobility rank %d of %d: %s\n", c.mobility, D,
                    c.mobility == D ? "moves in every task direction" : why.c_str());
        std::printf("condition (1): %s %s, %s %s; condition (2): %s\n", a1.name.c_str(), mob.cond1_arm1 ? "holds" : "fails",
                    a2.name.c_str(), mob.cond1_arm2 ? "holds" : "fails", mob.cond2 ? "holds" : "fails");
        const bool minimal = c.m + c.me == D && c.n + c.ne == D;
        std::printf("  (2.3.5: (1) and (2) together decide the mobility when each arm has exactly %d DOF with its\n"
                    "   equivalent joints; here %s has %d and %s %d%s)\n",
                    D, a1.name.c_str(), c.m + c.me, a2.name.c_str(), c.n + c.ne,
                    minimal ? "" : ", so the rank above decides");
        if (!tandem::cli::stdout_flushed()) {
            std::fprintf(stderr, "tandem_kin: the output did not all reach stdout (%s)\n", std::strerror(errno));
            return TANDEM_EXIT_BROKE;
        }
        return TANDEM_EXIT_OK;
    } catch (const Bad &b) {
        std::fprintf(stderr, "tandem_kin: %s: %s: %s\n", path.c_str(), b.field.c_str(), b.why.c_str());
        return TANDEM_EXIT_BAD_INPUT;
    } catch (const json::exception &e) {
        std::fprintf(stderr, "tandem_kin: %s: %s\n", path.c_str(), e.what());
        return TANDEM_EXIT_BAD_INPUT;
    } catch (const std::exception &e) {
        std::fprintf(stderr, "tandem_kin: %s: %s\n", path.c_str(), e.what());
        return TANDEM_EXIT_BAD_INPUT;
    }
}
