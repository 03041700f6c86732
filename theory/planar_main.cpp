// tandem_planar - the thesis's planar two-arm simulation (3.7): two 3-DOF arms
// with tip springs K1, K2 hold one object under the elastic cooperative law
// (3.6), Tables 3.2-3.7, reproduced as Sim I-IV with the designed figures.
//
// Readings where the thesis is silent or garbled (design section 11):
//  - arm 2's base is at (0.1, 0) with its hand turned by pi (Table 3.4 pose);
//  - Table 3.4's joint angles are 3pi/4, -pi/2, -pi/4 and pi/4, pi/2, pi/4
//    (printed rounded to 2.36, 1.57, 0.785; with the rounded values the hands
//    do not meet the object's frame);
//  - Sim I: the object starts 10 mm, 10 mm, 0.1 rad off its target (Table 3.5
//    rounds 0.434 to 0.43 and 0.424 to 0.42), the arms at rest at the target;
//  - "0.1 m in 1 s with 0.2 s transitions": rest to rest in 1.0 s, each blend
//    0.2 s long (2T of eq. 3-42);
//  - Sim IV: one run per direction (10 N, 10 N, 0.1 N m), Table 3.7 gains;
//  - the object's acceleration is measured ideally (from its motion), not
//    derived from the spring forces, which would leave the external force out.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "narm.hpp"
#include "planar.hpp"
extern "C" {
#include "ctl_traj.h"
}

using namespace tandem::narm;
using Eigen::Matrix3d;
using Eigen::Vector3d;
using Eigen::VectorXd;

namespace {

struct Config {
    Matrix3d K[2], M, kpmd, kvmd, kpd, kvd;
    double dt = 1e-4;
};

Config table_config(bool sim4)
{
    Config c;
    c.K[0] = c.K[1] = Vector3d(1.0e3, 2.0e3, 2.0).asDiagonal();   /* Table 3.2 */
    c.M = Vector3d(1.0, 1.0, 1.3e-3).asDiagonal();                /* Table 3.2 */
    if (sim4) {
        c.kpmd = Vector3d(500, 500, 500).asDiagonal();             /* Table 3.7 */
        c.kvmd = Vector3d(45, 45, 45).asDiagonal();
    } else {
        c.kpmd = Vector3d(4.0e3, 2.0e3, 1.0e3).asDiagonal();       /* Table 3.3 */
        c.kvmd = Vector3d(1.3e2, 90, 65).asDiagonal();
    }
    c.kpd = Vector3d(1e4, 1e4, 1e4).asDiagonal();                  /* Table 3.3 */
    c.kvd = Vector3d(2e2, 2e2, 2e2).asDiagonal();
    return c;
}

std::vector<PlanarLink> table_links()
{
    /* Table 3.2: l, g, m, I of links 1..3 (the same for both arms) */
    return {{0.3, 0.15, 0.1, 7.5e-4}, {0.3, 0.15, 0.1, 7.5e-4}, {0.05, 0.025, 0.05, 1.0e-5}};
}

// x, y, phi targets: one jerk-continuous move per direction (eq. 3-42, via the core's double build)
struct Target {
    ctl_traj_t tr[3];
    void hold(const Vector3d &x)
    {
        for (int k = 0; k < 3; ++k) {
            ctl_traj_hold(&tr[k], x(k));
        }
    }
    void move(const Vector3d &x0, const Vector3d &d, double duration, double transition)
    {
        for (int k = 0; k < 3; ++k) {
            ctl_traj_plan_move(&tr[k], x0(k), d(k), duration, transition);
        }
    }
    void eval(double t, Vector3d &x, Vector3d &v, Vector3d &a, Vector3d &j, Vector3d &s) const
    {
        for (int k = 0; k < 3; ++k) {
            ctl_traj_sample_t q;
            ctl_traj_eval(&tr[k], t, &q);
            x(k) = q.x;
            v(k) = q.v;
            a(k) = q.a;
            j(k) = q.j;
            s(k) = q.s;
        }
    }
};

Matrix3d dA(double phi)
{
    Matrix3d D = Matrix3d::Zero();
    D(0, 0) = -std::sin(phi);
    D(0, 1) = -std::cos(phi);
    D(1, 0) = std::cos(phi);
    D(1, 1) = -std::sin(phi);
    return D;
}

Matrix3d ddA(double phi)
{
    Matrix3d D = Matrix3d::Zero();
    D(0, 0) = -std::cos(phi);
    D(0, 1) = std::sin(phi);
    D(1, 0) = -std::sin(phi);
    D(1, 1) = -std::cos(phi);
    return D;
}

struct State {
    VectorXd q[2], dq[2];
    Vector3d X, dX;
};

struct Outputs {
    Vector3d xd[2], x[2], e_obj, de_obj, de_arm[2], xmd, F[2];
    VectorXd tau[2];
};

class Sim {
public:
    Sim(const Config &c, const Target &tg) : c_(c), tg_(tg)
    {
        arm_.emplace_back(table_links(), Eigen::Vector2d(0, 0), 0.0);
        arm_.emplace_back(table_links(), Eigen::Vector2d(0.1, 0), M_PI);
    }
    const PlanarArm &arm(int i) const { return arm_[i]; }
    Vector3d f_ext = Vector3d::Zero();

    // spring force on the object from arm i: F_i = A K_i A^T (x_i - x_m)  (3.6.1)
    Vector3d spring(const State &s, int i, Vector3d *dF = nullptr) const
    {
        const double phi = s.X(2);
        const Matrix3d A = planar_A(phi);
        const Vector3d d = arm_[i].pose(s.q[i]) - s.X;
        const Matrix3d AKA = A * c_.K[i] * A.transpose();
        if (dF) {
            const Matrix3d dAKA = (dA(phi) * c_.K[i] * A.transpose() + A * c_.K[i] * dA(phi).transpose()) * s.dX(2);
            *dF = dAKA * d + AKA * (arm_[i].jacobian(s.q[i]) * s.dq[i] - s.dX);
        }
        return AKA * d;
    }

    // the control law (3-27..3-41) at state s and time t; fills out
    void control(const State &s, double t, Outputs &o) const
    {
        Vector3d xmd, vmd, amd, jmd, smd;
        tg_.eval(t, xmd, vmd, amd, jmd, smd);
        Vector3d F[2], dF[2];
        for (int i = 0; i < 2; ++i) {
            F[i] = spring(s, i, &dF[i]);
        }
        const Matrix3d Mi = c_.M.inverse();
        const Vector3d am = Mi * (F[0] + F[1] + f_ext); /* measured motion */
        const Vector3d jm = Mi * (dF[0] + dF[1]);
        const Vector3d e = xmd - s.X, de = vmd - s.dX, dde = amd - am, ddde = jmd - jm;
        const Matrix3d kpm = c_.M * c_.kpmd, kvm = c_.M * c_.kvmd; /* eq. 3-41 */
        /* eq. 3-30 and its derivatives; allocation 1/2 each, no internal force (3.7.3) */
        const Vector3d Fmd = c_.M * amd + kpm * e + kvm * de;
        const Vector3d dFmd = c_.M * jmd + kpm * de + kvm * dde;
        const Vector3d ddFmd = c_.M * smd + kpm * dde + kvm * ddde;
        const double phi = s.X(2), w = s.dX(2), dw = am(2);
        const Matrix3d A = planar_A(phi);
        o.e_obj = e;
        o.de_obj = de;
        o.xmd = xmd;
        for (int i = 0; i < 2; ++i) {
            const Vector3d Fd = 0.5 * Fmd, dFd = 0.5 * dFmd, ddFd = 0.5 * ddFmd;
            const Matrix3d Ki = c_.K[i].inverse();
            /* eq. 3-27: x_id = x_m + A K^-1 A^T F_id, and its exact derivatives (the frame turns) */
            const Matrix3d C = A * Ki * A.transpose();
            const Matrix3d C1 = dA(phi) * Ki * A.transpose() + A * Ki * dA(phi).transpose();
            const Matrix3d C2 = ddA(phi) * Ki * A.transpose() + 2 * dA(phi) * Ki * dA(phi).transpose() +
                                A * Ki * ddA(phi).transpose();
            const Vector3d xd = s.X + C * Fd;
            const Vector3d vd = s.dX + C1 * w * Fd + C * dFd;
            const Vector3d ad = am + (C2 * w * w + C1 * dw) * Fd + 2 * C1 * w * dFd + C * ddFd;
            const PlanarArm &arm = arm_[i];
            const Eigen::MatrixXd J = arm.jacobian(s.q[i]);
            const Eigen::MatrixXd H = arm.inertia(s.q[i]);
            const Matrix3d Jinv = J.inverse();
            const Matrix3d W = Jinv.transpose() * H * Jinv; /* W_i = J^-T H J^-1 */
            const Matrix3d kp = W * c_.kpd - A * c_.K[i] * A.transpose(); /* eq. 3-41, erratum: A K A^-1 */
            const Matrix3d kv = W * c_.kvd;
            const Vector3d x = arm.pose(s.q[i]), v = J * s.dq[i];
            /* eq. 3-29 */
            o.tau[i] = H * Jinv * (ad - arm.jdot_qdot(s.q[i], s.dq[i])) + arm.coriolis(s.q[i], s.dq[i]) * s.dq[i] +
                       J.transpose() * (Fd + kv * (vd - v) + kp * (xd - x));
            o.xd[i] = xd;
            o.x[i] = x;
            o.de_arm[i] = vd - v;
            o.F[i] = F[i];
        }
    }

    // state derivative: arms H q'' + C q' = tau - J^T F_i, object M x'' = sum F_i + F_ext
    void deriv(const State &s, double t, State &d) const
    {
        Outputs o;
        control(s, t, o);
        for (int i = 0; i < 2; ++i) {
            const PlanarArm &arm = arm_[i];
            const Eigen::MatrixXd H = arm.inertia(s.q[i]);
            const VectorXd rhs = o.tau[i] - arm.coriolis(s.q[i], s.dq[i]) * s.dq[i] -
                                 arm.jacobian(s.q[i]).transpose() * o.F[i];
            d.q[i] = s.dq[i];
            d.dq[i] = H.ldlt().solve(rhs);
        }
        d.X = s.dX;
        d.dX = c_.M.inverse() * (o.F[0] + o.F[1] + f_ext);
    }

    void rk4(State &s, double t, double h) const
    {
        auto axpy = [](const State &a, const State &b, double k) {
            State r = a;
            for (int i = 0; i < 2; ++i) {
                r.q[i] += k * b.q[i];
                r.dq[i] += k * b.dq[i];
            }
            r.X += k * b.X;
            r.dX += k * b.dX;
            return r;
        };
        State k1 = s, k2 = s, k3 = s, k4 = s;
        deriv(s, t, k1);
        deriv(axpy(s, k1, h / 2), t + h / 2, k2);
        deriv(axpy(s, k2, h / 2), t + h / 2, k3);
        deriv(axpy(s, k3, h), t + h, k4);
        for (int i = 0; i < 2; ++i) {
            s.q[i] += h / 6 * (k1.q[i] + 2 * k2.q[i] + 2 * k3.q[i] + k4.q[i]);
            s.dq[i] += h / 6 * (k1.dq[i] + 2 * k2.dq[i] + 2 * k3.dq[i] + k4.dq[i]);
        }
        s.X += h / 6 * (k1.X + 2 * k2.X + 2 * k3.X + k4.X);
        s.dX += h / 6 * (k1.dX + 2 * k2.dX + 2 * k3.dX + k4.dX);
    }

private:
    Config c_;
    const Target &tg_;
    std::vector<PlanarArm> arm_;
};

struct Record {
    std::vector<double> t;
    std::vector<Vector3d> e_obj, de_obj, e_arm[2], de_arm[2], xmd, xm, x[2], defl[2];
    std::vector<double> phi;
};

State initial_state(const Vector3d &X0)
{
    State s;
    s.q[0] = Vector3d(3 * M_PI / 4, -M_PI / 2, -M_PI / 4); /* Table 3.4, exact */
    s.q[1] = Vector3d(M_PI / 4, M_PI / 2, M_PI / 4);
    s.dq[0] = s.dq[1] = Vector3d::Zero();
    s.X = X0;
    s.dX = Vector3d::Zero();
    return s;
}

Record run(Sim &sim, State s, double T, double t_force = -1, Vector3d force = Vector3d::Zero())
{
    Record r;
    const double h = 1e-4;
    const int n = (int)std::lround(T / h);
    for (int k = 0; k <= n; ++k) {
        const double t = k * h;
        sim.f_ext = (t_force >= 0 && t >= t_force) ? force : Vector3d::Zero();
        if (k % 10 == 0) {  // record every 1 ms
            Outputs o;
            sim.control(s, t, o);
            r.t.push_back(t);
            r.e_obj.push_back(o.e_obj);
            r.de_obj.push_back(o.de_obj);
            r.xmd.push_back(o.xmd);
            r.xm.push_back(s.X);
            r.phi.push_back(s.X(2));
            for (int i = 0; i < 2; ++i) {
                r.e_arm[i].push_back(o.xd[i] - o.x[i]);
                r.de_arm[i].push_back(o.de_arm[i]);
                r.x[i].push_back(o.x[i]);
                /* deflection in the object frame: A^T (x_i - x_m) */
                r.defl[i].push_back(planar_A(s.X(2)).transpose() * (o.x[i] - s.X));
            }
        }
        if (k < n) {
            sim.rk4(s, t, h);
        }
    }
    return r;
}

double settle(const std::vector<double> &v, double dt)
{
    double fin = v.back(), peak = 0;
    for (double x : v) {
        peak = std::max(peak, std::fabs(x - fin));
    }
    for (int i = (int)v.size() - 1; i >= 0; --i) {
        if (std::fabs(v[i] - fin) > 0.02 * peak) {
            return (i + 1) * dt;
        }
    }
    return 0;
}

// the designed error system (3-39 with the designed blocks of 3-40), A along the recorded object angle
struct Designed {
    std::vector<Vector3d> e, e1, e2;
};
Designed designed(const Config &c, const Record &r, Vector3d e0, Vector3d de0, Vector3d e10, Vector3d de10,
                  Vector3d e20, Vector3d de20)
{
    Designed d;
    const double h = 1e-5;
    const int per = 100;
    Vector3d e = e0, de = de0, ei[2] = {e10, e20}, dei[2] = {de10, de20};
    const Matrix3d Mi = c.M.inverse();
    for (size_t k = 0; k < r.t.size(); ++k) {
        d.e.push_back(e);
        d.e1.push_back(ei[0]);
        d.e2.push_back(ei[1]);
        const Matrix3d A = planar_A(r.phi[k]);
        for (int j = 0; j < per; ++j) {  // semi-implicit Euler at 10 us, fine enough for 3 % on settling
            Vector3d coupling = Vector3d::Zero();
            for (int i = 0; i < 2; ++i) {
                coupling += A * c.K[i] * A.transpose() * ei[i];
                Vector3d ddei = -c.kvd * dei[i] - c.kpd * ei[i];
                dei[i] += h * ddei;
                ei[i] += h * dei[i];
            }
            Vector3d dde = -c.kvmd * de - c.kpmd * e + Mi * coupling;
            de += h * dde;
            e += h * de;
        }
    }
    return d;
}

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

const char *kDir[3] = {"x", "y", "phi"};

}  // namespace

int main(int argc, char **argv)
{
    if (argc < 3 || std::string(argv[1]) != "run") {
        std::fprintf(argc < 2 || std::string(argv[1]) == "--help" ? stdout : stderr,
                     "usage: tandem_planar run sim1|sim2|sim3|sim4 [--report F.json] [--csv DIR]\n"
                     "  The thesis's planar two-arm simulation (3.7): Sim I vibration, II transport,\n"
                     "  III disturbed transport, IV step force; figures against the designed error system.\n");
        return argc >= 2 && std::string(argv[1]) == "--help" ? 0 : 2;
    }
    std::string sim = argv[2], report, csv;
    for (int i = 3; i < argc; ++i) {
        std::string a = argv[i];
        if (a == "--report" && i + 1 < argc) {
            report = argv[++i];
        } else if (a == "--csv" && i + 1 < argc) {
            csv = argv[++i];
        } else {
            std::fprintf(stderr, "tandem_planar: unknown argument '%s'\n", a.c_str());
            return 2;
        }
    }
    if (sim != "sim1" && sim != "sim2" && sim != "sim3" && sim != "sim4") {
        std::fprintf(stderr, "tandem_planar: unknown simulation '%s' (sim1, sim2, sim3 or sim4)\n", sim.c_str());
        return 2;
    }
    const Vector3d target(0.05, 0.3 * std::sqrt(2.0), 0.0); /* Table 3.4: (0.05, 0.424, 0) */
    const Vector3d disturbance(0.01, 0.01, 0.1);              /* Table 3.5 */
    const Vector3d distance(0.1, 0.1, 0.3);                    /* Table 3.6 */
    std::string json = "{\"simulation\": \"" + sim + "\"";
    bool passed = true;
    std::string lines;
    char b[512];

    if (sim == "sim1" || sim == "sim2" || sim == "sim3") {
        Config c = table_config(false);
        Target tg;
        if (sim == "sim1") {
            tg.hold(target);
        } else {
            tg.move(target, distance, 1.0, 0.2);
        }
        Sim s(c, tg);
        const bool disturbed = sim != "sim2";
        Record r = run(s, initial_state(disturbed ? Vector3d(target + disturbance) : target), sim == "sim1" ? 0.4 : 1.5);
        if (!csv.empty()) {
            write_csv(csv + "/" + sim + ".csv", r);
        }
        const double dt = 1e-3;
        json += ", \"directions\": {";
        for (int k = 0; k < 3; ++k) {
            json += std::string(k ? ", " : "") + "\"" + kDir[k] + "\": {";
            if (disturbed) {
                const int n = sim == "sim1" ? (int)r.t.size() : 400;
                Record w = r;
                for (auto *v : {&w.e_obj, &w.e_arm[0], &w.e_arm[1]}) {
                    v->resize(n);
                }
                w.t.resize(n);
                w.phi.resize(n);
                // the designed system starts from the law's own errors and rates at t = 0
                // (x'_id(0) is not zero: the deflected springs accelerate the object at once)
                Outputs o0;
                s.control(initial_state(target + disturbance), 0.0, o0);
                Designed d = designed(c, w, o0.e_obj, o0.de_obj, o0.xd[0] - o0.x[0], o0.de_arm[0], o0.xd[1] - o0.x[1],
                                      o0.de_arm[1]);
                const double os = settle(comp(w.e_obj, k), dt), os_exp = settle(comp(d.e, k), dt);
                const double as = std::max(settle(comp(w.e_arm[0], k), dt), settle(comp(w.e_arm[1], k), dt));
                const double as_exp = std::max(settle(comp(d.e1, k), dt), settle(comp(d.e2, k), dt));
                const double plotted0 = -r.e_arm[0][0](k); /* Fig. 3.20 plots x_i - x_id */
                json += "\"object_settle_s\": " + fmt(os) + ", \"expected_object_settle_s\": " + fmt(os_exp) +
                        ", \"arm_settle_s\": " + fmt(as) + ", \"expected_arm_settle_s\": " + fmt(as_exp) +
                        ", \"arm_initial_error_as_plotted\": " + fmt(plotted0);
                const bool ok = std::fabs(os - os_exp) <= 0.03 * os_exp && std::fabs(as - as_exp) <= 0.03 * as_exp;
                const bool sign_ok = k == 0 ? plotted0 > 0 : plotted0 < 0;
                passed = passed && ok && (sim == "sim3" || sign_ok);
                std::snprintf(b, sizeof b,
                              "  %-3s object settles %.1f ms (designed %.1f), arms %.1f ms (designed %.1f), "
                              "arm initial error as plotted %+.4f%s\n",
                              kDir[k], os * 1e3, os_exp * 1e3, as * 1e3, as_exp * 1e3, plotted0,
                              ok ? "" : "  FAIL");
                lines += b;
            }
            if (sim != "sim1") {
                double mx = 0;
                const size_t from = sim == "sim3" ? 400 : 0; /* Sim III: after the disturbance has settled */
                for (size_t i = from; i < r.t.size(); ++i) {
                    mx = std::max(mx, std::fabs(r.e_obj[i](k)));
                }
                json += std::string(disturbed ? ", " : "") + "\"max_tracking_error\": " + fmt(mx);
                const bool ok = sim == "sim3" || mx < 1e-5;
                passed = passed && ok;
                std::snprintf(b, sizeof b, "  %-3s max tracking error %.3g%s%s\n", kDir[k], mx,
                              sim == "sim3" ? " (after 0.4 s)" : "", ok ? "" : "  FAIL (>= 1e-5)");
                lines += b;
            }
            json += "}";
        }
        json += "}";
    } else {
        Config c = table_config(true);
        const Vector3d force(10, 10, 0.1); /* Fig. 3.30 */
        json += ", \"directions\": {";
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
                            std::fabs(d1 - d_exp) <= 0.01 * std::fabs(d_exp) &&
                            std::fabs(d2 - d_exp) <= 0.01 * std::fabs(d_exp);
            passed = passed && ok;
            json += std::string(k ? ", " : "") + "\"" + kDir[k] + "\": {\"steady_deviation\": " + fmt(dev) +
                    ", \"expected_deviation\": " + fmt(dev_exp) + ", \"spring_deflection\": [" + fmt(d1) + ", " +
                    fmt(d2) + "], \"expected_spring_deflection\": " + fmt(d_exp);
            if (k == 2) {
                json += ", \"expected_deviation_with_1.25e-3\": " + fmt(f(k) / (1.25e-3 * c.kpmd(k, k)));
            }
            json += "}";
            std::snprintf(b, sizeof b, "  %-3s steady deviation %.5g (F/(M K_pmd) = %.5g), spring deflections %.5g / %.5g (expected %.5g)%s\n",
                          kDir[k], dev, dev_exp, d1, d2, d_exp, ok ? "" : "  FAIL");
            lines += b;
        }
        json += "}";
        lines += "  (phi: with Fig. 3.30's 0.625 N m/rad, i.e. I = 1.25e-3, the deviation would be 0.16 rad)\n";
    }
    json += std::string(", \"passed\": ") + (passed ? "true" : "false") + "}";
    std::printf("%s: %s\n%s", sim.c_str(), passed ? "PASSED" : "FAILED", lines.c_str());
    if (!report.empty()) {
        std::ofstream(report) << json << "\n";
    }
    return passed ? 0 : 1;
}
