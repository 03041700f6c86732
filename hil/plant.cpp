#include "plant.hpp"

#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <string>

namespace tandem {

namespace {
constexpr int kMaxContacts = 4;

// ODE's own messages (e.g. its LCP solver giving up on one step's contacts)
// are counted per thread and reported with the run, not printed raw
thread_local long solver_messages_seen = 0;
thread_local std::string solver_first_message;

void on_solver_message(int num, const char *msg, va_list ap)
{
    ++solver_messages_seen;
    if (solver_first_message.empty()) {
        char text[256];
        std::vsnprintf(text, sizeof text, msg, ap);
        solver_first_message = "ODE message " + std::to_string(num) + ": " + text;
    }
}
}  // namespace

long Plant::solver_messages() const { return solver_messages_seen - solver_messages_at_start_; }

std::string Plant::first_solver_message() const { return solver_messages() > 0 ? solver_first_message : ""; }

Plant::Plant(const Params &p)
{
    static bool inited = false;
    if (!inited) {
        dInitODE2(0);
        dSetMessageHandler(on_solver_message);
        inited = true;
    }
    solver_messages_at_start_ = solver_messages_seen;  // this run's messages only
    solver_first_message.clear();
    const double r = screw_radius(p);
    const double W = effective_axis_mass(p);
    kt_over_r_ = p.get("plant.kt") / r;
    i_limit_ = p.get("plant.current_limit");
    tau_i_ = 1.0 / (2.0 * M_PI * p.get("plant.current_bw"));
    k_[0] = p.get("plant.k1");
    k_[1] = p.get("plant.k2");
    c_[0] = p.get("plant.c1");
    c_[1] = p.get("plant.c2");
    travel_ = p.get("plant.spring_travel");
    fc_ = p.get("plant.coulomb");
    b_ = p.get("plant.viscous");
    wall_x_ = p.get("plant.wall_x");
    wall_k_ = p.get("plant.wall_k");
    mu_ = p.get("plant.mu");
    substeps_ = (int)p.get("plant.substeps");
    width_ = p.get("plant.payload_width");
    pad_t_ = 0.01;
    pad_h_ = 0.03;
    payload_h_ = 0.06;
    L0_ = 0.03;
    const double M = p.get("plant.payload_mass");
    const double m_pad = p.get("plant.pad_mass");
    wall_c_ = 2.0 * 0.2 * std::sqrt(wall_k_ * (M + 2 * m_pad));  // lightly damped contact
    const double gap = p.get("plant.start_gap");

    world_ = dWorldCreate();
    dWorldSetGravity(world_, 0, 0, -p.get("plant.gravity"));
    dWorldSetCFM(world_, 1e-10);
    contacts_ = dJointGroupCreate(0);

    dMass m;
    payload_ = dBodyCreate(world_);
    dMassSetBoxTotal(&m, M, width_, 0.04, payload_h_);
    dBodySetMass(payload_, &m);
    dBodySetPosition(payload_, 0, 0, 0);
    payload_geom_ = dCreateBox(nullptr, width_, 0.04, payload_h_);
    dGeomSetBody(payload_geom_, payload_);

    for (int i = 0; i < 2; ++i) {
        const double side = i == 0 ? -1.0 : 1.0;
        const double pad_x = side * (width_ / 2 + pad_t_ / 2 + gap);
        // the carriage moves along the rail only: the plant integrates it
        // itself (mass W, motor, rail friction, the spring); ODE carries the
        // pads, the payload and their contacts
        car_x_[i] = pad_x + side * L0_;
        car_v_[i] = 0;
        W_ = W;
        offset_[i] = -side * (L0_ + pad_t_ / 2 + width_ / 2);

        pad_[i] = dBodyCreate(world_);
        dMassSetBoxTotal(&m, m_pad, pad_t_, 0.03, pad_h_);
        dBodySetMass(pad_[i], &m);
        dBodySetPosition(pad_[i], pad_x, 0, 0);
        pad_slider_[i] = dJointCreateSlider(world_, nullptr);
        dJointAttach(pad_slider_[i], pad_[i], nullptr);
        dJointSetSliderAxis(pad_slider_[i], 1, 0, 0);
        pad_geom_[i] = dCreateBox(nullptr, pad_t_, 0.03, pad_h_);
        dGeomSetBody(pad_geom_[i], pad_[i]);
    }
    // stand under the payload (narrower than it, below the pads), and the tray
    stand_geom_ = dCreateBox(nullptr, width_ * 0.5, 0.04, 0.02);
    dGeomSetPosition(stand_geom_, 0, 0, -payload_h_ / 2 - 0.01);
    tray_geom_ = dCreatePlane(nullptr, 0, 0, 1, -0.25);
    feedback_.reserve(64);
}

Plant::~Plant()
{
    dJointGroupDestroy(contacts_);
    for (dGeomID g : {pad_geom_[0], pad_geom_[1], payload_geom_, stand_geom_, tray_geom_}) {
        dGeomDestroy(g);
    }
    dWorldDestroy(world_);
}

void Plant::command(int axis, double amps, bool enabled)
{
    i_cmd_[axis] = enabled ? std::fmax(-i_limit_, std::fmin(i_limit_, amps)) : 0.0;
    enabled_[axis] = enabled;
}

void Plant::remove_stand() { stand_ = false; }

void Plant::restore_stand()
{
    // wherever the payload is now: a hand goes under it, not back where the stand first stood
    const dReal *pm = dBodyGetPosition(payload_);
    dGeomSetPosition(stand_geom_, pm[0], 0, pm[2] - payload_h_ / 2 - 0.01);
    stand_ = true;
}

namespace {
// contact compliance, m/N per substep-scaled unit (ODE's CFM): about 1e-5 um per N
constexpr double kContactCfm = 1e-6;
}  // namespace

void Plant::collide(dGeomID a, dGeomID b, int pad)
{
    dContactGeom cg[kMaxContacts];
    int n = dCollide(a, b, kMaxContacts, cg, sizeof(dContactGeom));
    for (int k = 0; k < n; ++k) {
        dContact c{};
        c.geom = cg[k];
        // a touch of compliance in each contact keeps the LCP of a box held
        // between two faces (four points on each, all with friction: redundant
        // constraints) well posed; without it ODE's solver now and then fails
        // ("LCP internal error") and lets a held payload slip for a step
        c.surface.mode = dContactApprox1 | dContactSoftCFM;
        c.surface.soft_cfm = kContactCfm;
        c.surface.mu = pad >= 0 ? mu_ : 0.3;
        dJointID j = dJointCreateContact(world_, contacts_, &c);
        dJointAttach(j, dGeomGetBody(a), dGeomGetBody(b));
        if (pad >= 0) {
            // capacity is reserved, so the address stays valid for this substep
            feedback_.emplace_back();
            feedback_pad_.push_back(pad);
            dJointSetFeedback(j, &feedback_.back());
        }
    }
}

void Plant::substep(double h)
{
    feedback_.clear();
    feedback_pad_.clear();
    // contacts: pads with the payload (feedback kept), stand, tray, pad with pad
    for (int i = 0; i < 2; ++i) {
        collide(pad_geom_[i], payload_geom_, i);
    }
    if (stand_) {
        collide(payload_geom_, stand_geom_, -1);
    }
    collide(payload_geom_, tray_geom_, -1);
    collide(pad_geom_[0], pad_geom_[1], -2);
    double f_spring[2];
    for (int i = 0; i < 2; ++i) {
        // motor: first-order current loop, exact over the substep for a held set-point
        const double a = std::exp(-h / tau_i_);
        const double i0 = i_[i];
        i_[i] = i_cmd_[i] + (i0 - i_cmd_[i]) * a;
        i_avg_[i] = i_cmd_[i] + (i0 - i_cmd_[i]) * (tau_i_ / h) * (1 - a);
        const dReal *vp = dBodyGetLinearVel(pad_[i]);
        const dReal *pp = dBodyGetPosition(pad_[i]);
        // spring: deflection = x_i - x_m as seen at the pad
        const double side = i == 0 ? -1.0 : 1.0;
        const double defl = car_x_[i] - side * L0_ - pp[0];
        double fs = k_[i] * defl + c_[i] * (car_v_[i] - vp[0]);
        const double over = std::fabs(defl) - travel_;
        if (over > 0) {  // end stop: stiff and damped
            fs += (defl > 0 ? 1 : -1) * (2e5 * over) + 50.0 * (car_v_[i] - vp[0]);
        }
        f_spring[i] = fs;
        dBodyAddForce(pad_[i], fs, 0, 0);
    }
    const dReal *pm = dBodyGetPosition(payload_);
    const dReal *vm = dBodyGetLinearVel(payload_);
    f_wall_ = 0;
    const double pen = pm[0] + width_ / 2 - wall_x_;
    if (pen > 0 && std::fabs(pm[2]) < payload_h_) {
        f_wall_ = -(wall_k_ * pen + wall_c_ * std::fmax(0.0, vm[0]));
        if (f_wall_ > 0) {
            f_wall_ = 0;
        }
    }
    dBodyAddForce(payload_, f_wall_ + f_ext_, 0, 0);
    dWorldStep(world_, h);
    for (int i = 0; i < 2; ++i) {
        // the carriage over the substep (semi-implicit Euler, as ODE steps
        // bodies): the motor, viscous friction and the spring, then Coulomb
        // friction at the velocity level as a constraint would act: it stops
        // the carriage if it can, else takes f_c h / W off its speed
        const double fm = kt_over_r_ * i_avg_[i] - b_ * car_v_[i] - f_spring[i];
        const double v = car_v_[i] + h * fm / W_;
        const double dv = h * fc_ / W_;
        car_v_[i] = std::fabs(v) <= dv ? 0.0 : v - (v > 0 ? dv : -dv);
        car_x_[i] += h * car_v_[i];
    }
    normal_ = {0, 0};
    for (size_t k = 0; k < feedback_.size(); ++k) {
        // the force on the payload (body 2 of the pad contact) along x, pushed inward
        const double fx = feedback_[k].f2[0];
        normal_[feedback_pad_[k]] += feedback_pad_[k] == 0 ? fx : -fx;
    }
    dJointGroupEmpty(contacts_);
}

void Plant::step(double period)
{
    const double h = period / substeps_;
    for (int s = 0; s < substeps_; ++s) {
        substep(h);
    }
    t_ += period;
}

Truth Plant::truth() const
{
    Truth t{};
    const dReal *pm = dBodyGetPosition(payload_);
    const dReal *vm = dBodyGetLinearVel(payload_);
    t.x_m = pm[0];
    t.v_m = vm[0];
    t.z_m = pm[2];
    for (int i = 0; i < 2; ++i) {
        const dReal *pp = dBodyGetPosition(pad_[i]);
        const dReal *vp = dBodyGetLinearVel(pad_[i]);
        const double side = i == 0 ? -1.0 : 1.0;
        t.x[i] = car_x_[i] + offset_[i];
        t.v[i] = car_v_[i];
        t.defl[i] = car_x_[i] - side * L0_ - pp[0];
        t.f[i] = k_[i] * t.defl[i] + c_[i] * (car_v_[i] - vp[0]);
        t.n[i] = normal_[i];
        t.current[i] = i_[i];
    }
    t.f_wall = f_wall_;
    t.f_ext = f_ext_;
    t.dropped = t.z_m < -(payload_h_ / 2 + pad_h_ / 2);
    t.present = std::fabs(t.z_m) < 0.01;
    return t;
}

}  // namespace tandem
