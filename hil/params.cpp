#include "params.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <sstream>

extern "C" {
#include "decimal.h"
}
#include "param_file.hpp"

namespace tandem {

static const tandem_param_info_t *info(const std::string &name) { return param_info(name); }

static std::string fmt(double v)
{
    char b[64];
    std::snprintf(b, sizeof b, "%.10g", v);
    return b;
}

Params::Params()
{
    for (const auto &p : tandem_params_all) {
        v_[p.name] = p.def;
        txt_[p.name] = fmt(p.def);
        order_.push_back(p.name);
    }
}

void Params::set(const std::string &name, const std::string &value)
{
    const tandem_param_info_t *in = info(name);
    if (!in) {
        throw ParamError{name, "unknown parameter '" + name + "' (see firmware/params/params.csv)"};
    }
    std::string val = value;
    if (name == "ctl.alloc") {  // the allocation also takes names
        if (val == "half") {
            val = "0.5";
        } else if (val == "stiffness") {
            val = "-1";
        }
    }
    if (name == "ctl.law") {  // the law is chosen by name or by number
        static const char *const laws[] = {"elastic",         "rigid",
                                           "virtual-target",  "leader-follower",
                                           "leader-follower-kim", "leader-follower-traj"};
        for (size_t i = 0; i < sizeof laws / sizeof laws[0]; ++i) {
            if (val == laws[i]) {
                val = std::to_string(i);
            }
        }
        char *end = nullptr;
        const long n = std::strtol(val.c_str(), &end, 10);
        if (val.empty() || *end != '\0' || n < 0 || n > 5) {
            throw ParamError{name, "'ctl.law' is one of elastic, rigid, virtual-target, leader-follower, "
                                   "leader-follower-kim, leader-follower-traj (or 0-5), got '" + value + "'"};
        }
    }
    int32_t m;
    int8_t e;
    if (!decimal_parse(val.c_str(), &m, &e)) {
        throw ParamError{name, "'" + name + "' needs a number, got '" + value + "'"};
    }
    double d = std::strtod(val.c_str(), nullptr);
    if (d < in->min || d > in->max) {
        throw ParamError{name, "'" + name + "' = " + value + " is out of range [" + fmt(in->min) + ", " +
                                   fmt(in->max) + "] " + in->unit};
    }
    v_[name] = d;
    txt_[name] = val;
    explicit_[name] = 1;
}

void Params::set_number(const std::string &name, double value) { set(name, fmt(value)); }

void Params::load_controller_file(const std::string &path)
{
    std::vector<ParamRow> rows;
    try {
        rows = read_param_rows(path);
    } catch (const ParamFileError &e) {
        throw ParamError{e.where, e.message};
    }
    for (const ParamRow &r : rows) {
        if (r.name.rfind("ctl.", 0) != 0 && r.name.rfind("model.", 0) != 0) {
            throw ParamError{r.name, r.where + ": '" + r.name + "' is not the controller's (ctl.*, model.*): a parameter "
                                         "file loads into the controller, the plant keeps its own truth"};
        }
        try {
            set(r.name, r.value);
        } catch (const ParamError &e) {
            throw ParamError{e.key, r.where + ": " + e.message};
        }
    }
}

std::pair<double, double> Params::range(const std::string &name) const
{
    const tandem_param_info_t *in = info(name);
    if (!in) {
        throw ParamError{name, "unknown parameter '" + name + "'"};
    }
    return {in->min, in->max};
}

double Params::get(const std::string &name) const
{
    auto it = v_.find(name);
    if (it == v_.end()) {
        throw ParamError{name, "unknown parameter '" + name + "'"};
    }
    return it->second;
}

std::string Params::text(const std::string &name) const { return txt_.at(name); }

void Params::resolve_model(bool nominal)
{
    std::optional<Params> defaults;  // the schema's, built only when asked for
    if (nominal) {
        defaults.emplace();
    }
    const Params &src = nominal ? *defaults : *this;
    auto get = [&](const std::string &name) { return src.get(name); };
    auto follow = [&](const std::string &m, double value) {
        if (!was_set(m)) {
            v_[m] = value;
            txt_[m] = fmt(value);
        }
    };
    const double r = screw_radius(src);
    const double W = effective_axis_mass(src);
    follow("model.M", get("plant.payload_mass") + 2.0 * get("plant.pad_mass"));
    follow("model.m_payload", get("plant.payload_mass"));
    follow("model.W1", W);
    follow("model.W2", W);
    follow("model.k1", get("plant.k1"));
    follow("model.k2", get("plant.k2"));
    follow("model.c1", get("plant.c1"));
    follow("model.c2", get("plant.c2"));
    follow("model.viscous1", get("plant.viscous"));
    follow("model.viscous2", get("plant.viscous"));
    follow("model.coulomb1", get("plant.coulomb"));
    follow("model.coulomb2", get("plant.coulomb"));
    follow("model.force_per_amp", get("plant.kt") / r);
    follow("model.current_limit", get("plant.current_limit"));
    follow("model.mu", get("plant.mu"));
    follow("model.gravity", get("plant.gravity"));
    follow("model.enc_m_per_count", get("plant.lead") / get("plant.enc_cpr"));
}

double screw_radius(const Params &p) { return p.get("plant.lead") / (2.0 * M_PI); }

double effective_axis_mass(const Params &p)
{
    const double r = screw_radius(p);
    return p.get("plant.carriage_mass") + p.get("plant.rotor_inertia") / (r * r);
}

std::string Params::firmware_file_text() const
{
    std::ostringstream o;
    o << "# generated by the HIL from the run's parameters\n";
    for (const auto &n : order_) {
        if (n.rfind("ctl.", 0) == 0 || n.rfind("model.", 0) == 0) {
            o << n << " " << txt_.at(n) << "\n";
        }
    }
    return o.str();
}

}  // namespace tandem
