// params.hpp - every parameter of a run (plant, ctl, model, scenario) by name,
// validated against the one schema (firmware/params/params.csv).
#pragma once

#include <map>
#include <string>
#include <vector>

namespace tandem {

struct ParamError {
    std::string key, message;
};

class Params {
public:
    Params();  // schema defaults
    // Set name=value from text; throws ParamError naming the key when unknown,
    // not a number, or out of the schema's [min, max].
    void set(const std::string &name, const std::string &value);
    void set_number(const std::string &name, double value);
    // The schema's [min, max] of a parameter.
    std::pair<double, double> range(const std::string &name) const;
    double get(const std::string &name) const;
    bool was_set(const std::string &name) const { return explicit_.count(name) != 0; }
    // Resolve model.* from plant.* unless set explicitly (the controller is
    // told the testbed it runs on, as if calibrated).
    // model.* not set follow plant.* (as if calibrated), or, nominal, params.csv's defaults of plant.*
    void resolve_model(bool nominal = false);
    // The text the firmware loads: "name value" for ctl.* and model.*.
    std::string firmware_file_text() const;
    // Exact decimal text of a value as written (for param writes over CAN).
    std::string text(const std::string &name) const;
    const std::vector<std::string> &names() const { return order_; }
    // Load a parameter file in the schema's own format (params.csv's columns
    // name,unit,default,min,max,description; "default" holds the value), as
    // written by tandem_calibrate --out. Only the controller's keys (ctl.*,
    // model.*) may be in it: the plant keeps its truth. Throws ParamError
    // naming the file, line and key.
    void load_controller_file(const std::string &path);

private:
    std::map<std::string, double> v_;
    std::map<std::string, std::string> txt_;
    std::map<std::string, int> explicit_;
    std::vector<std::string> order_;
};

// Quantities of the testbed derived from plant.*: one definition for the
// plant model and for the model.* values the controller is given.
double screw_radius(const Params &p);         // r = lead / (2 pi)
double effective_axis_mass(const Params &p);  // W = m_c + J_m / r^2 (the rotor seen at the carriage)

}  // namespace tandem
