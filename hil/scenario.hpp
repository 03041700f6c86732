// scenario.hpp - scenario files and scenario kinds. A .scn file names a kind,
// overrides parameters and gives the kind's tolerances (check.*: every one
// the kind judges with, no others). A kind is one file in hil/scenarios/
// that says what it derives from the testbed, what it does once the grasp
// has settled (and keeps meanwhile), and how the run is judged; it ends with
// TANDEM_KIND(ClassName), and the build takes every file of the folder.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "params.hpp"
#include "record.hpp"
#include "report.hpp"

namespace tandem {

// Bad input (a scenario file, an option): exit status 2, the message names the key.
struct BadInput {
    std::string key, message;
};

// What a kind may do when it acts: commands over the bus as the host node,
// and the plant-side events the controller is not told of.
class Host {
public:
    virtual ~Host() = default;
    // HOST_CMD MOVE / INSERT by distance (over ctl.move_duration and ctl.move_transition).
    virtual void move(double distance, bool insert) = 0;
    // HOST_CMD STEP: the target steps by distance.
    virtual void step(double distance) = 0;
    // HOST_CMD PARAM_WRITE of a ctl.* or model.* parameter.
    virtual void param_write(const std::string &name, double value) = 0;
    // A constant external force on the payload along the rail, from now on.
    virtual void external_force(double newtons) = 0;
    // The pads' friction coefficient from now on (the controller is not told).
    virtual void pad_friction(double mu) = 0;
    // A line in the log and (unless quiet) on the console.
    virtual void event(const std::string &kind, const std::string &text) = 0;
    // The controller's mode, as its heartbeat last said.
    virtual int mode() const = 0;
    // Cycles since the action.
    virtual int since_action() const = 0;
};

// What a kind does from its action on, and the state it keeps meanwhile:
// one object per run, made by Kind::act.
class Action {
public:
    explicit Action(double duration_s) : duration_s_(duration_s) {}
    virtual ~Action() = default;
    // how long the run goes on from the action (s)
    double duration_s() const { return duration_s_; }
    // every cycle after the action, for kinds that act in stages
    virtual void tick(Host &, const Params &) {}

private:
    double duration_s_;
};

class Derivation;

// The tolerances of one scenario file.
class Checks {
public:
    explicit Checks(std::map<std::string, double> v) : v_(std::move(v)) {}
    double operator[](const std::string &key) const { return v_.at(key); }

private:
    std::map<std::string, double> v_;
};

class Kind {
public:
    virtual ~Kind() = default;
    virtual std::string name() const = 0;
    // the check.* keys (without "check.") this kind judges with
    virtual std::vector<std::string> check_keys() const = 0;
    // the scenario.* keys (without "scenario.") this kind uses; setting another is an error, not a
    // quantity silently ignored (scenario.kill_at applies to every kind)
    virtual std::vector<std::string> scenario_keys() const = 0;
    // The scenario.* quantities this kind uses and leaves to the testbed
    // (derive.hpp: each left at 0 is derived, with its reason), and why the
    // kind cannot be judged on this testbed where it cannot.
    virtual void derive(Derivation &) const {}
    // The action, once the payload has rested on friction alone at rest_x:
    // its first commands, and the run from then on.
    virtual std::unique_ptr<Action> act(Host &host, const Params &p, double rest_x) const = 0;
    // The figures and checks of a finished run.
    virtual void judge(const Record &r, const Checks &c, Report &rep) const = 0;
    // This kind loses the grasp on purpose (the generic "never dropped" and
    // "never FAULT" checks do not apply to it).
    virtual bool loses_grasp() const { return false; }
    // On a real rig (tandem_hil rig: no truth in the record, the sensors' readings only, the model for the
    // testbed): why this kind cannot run there (empty: it can), and its own figures from what the bus shows
    // (the rig's generic checks come first: docs/hil.md "A real rig"). Nothing claimed by default.
    virtual std::string rig_refusal() const { return ""; }
    virtual void judge_on_rig(const Record &, const Checks &, Report &) const {}
};

// Every kind, by name (their names in order).
const Kind *find_kind(const std::string &name);
std::vector<std::string> kind_names();

// A kind's registration, at start-up: TANDEM_KIND(ClassName) at the end of its
// file (two kinds of one name are refused when the program starts).
struct KindRegistration {
    explicit KindRegistration(std::unique_ptr<Kind> kind);
};
#define TANDEM_KIND(Class) static const ::tandem::KindRegistration tandem_kind_registration_{std::make_unique<Class>()}

struct Scenario {
    std::string name, description;
    const Kind *kind = nullptr;
    std::map<std::string, double> checks;
};

// Read a scenario file: "key = value" lines; keys are kind, description, any
// parameter of the schema (set into params), or check.* tolerances. Throws
// BadInput with file:line for an unknown, repeated or malformed key, a
// missing or non-finite tolerance, a scenario.* quantity the kind does not use, or no kind.
Scenario load_scenario(const std::string &path, Params &params);

// BadInput (the message starting with where) unless key is not a scenario.* key or one the kind uses
void check_scenario_key(const Kind &kind, const std::string &key, const std::string &where);

}  // namespace tandem
