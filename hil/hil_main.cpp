// tandem_hil - the ODE testbed as the plant-side CAN nodes (two drives, the
// tip/payload sensor node, the SYNC master) and the scenario host, running the
// controller firmware in lock-step (or paced in real time) and reporting the
// measured figures against the theory.
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "analysis.hpp"
#include "lcm_log.hpp"
#include "link.hpp"
#include "params.hpp"
#include "plant.hpp"
#include "replay.hpp"
#include "tandem/can_frame_t.hpp"
#include "tandem/ctl_state_t.hpp"
#include "tandem/event_t.hpp"
#include "tandem/params_t.hpp"
#include "tandem/truth_t.hpp"
#include "tandem_params_all.h"
#include "tandem_proto.h"
extern "C" {
#include "decimal.h"
}

namespace tandem {
namespace {

constexpr double kPeriod = 1e-3;
const char *kModeNames[] = {"IDLE", "APPROACH", "GRASP", "HOLD", "MOVE", "INSERT", "RELEASE", "FAULT"};
const char *kFaultNames[] = {"none", "payload lost", "deflection limit", "input timeout", "drive"};
enum { OP_PARAM_WRITE = 1, OP_PARAM_READ = 2, OP_MODE = 3, OP_MOVE = 4, OP_INSERT = 5, OP_STEP = 6 };

struct BadInput {
    std::string key, message;
};

struct Options {
    std::string scenario_path, bus = "hub", numeric = "float", log, report, firmware_dir;
    std::vector<std::pair<std::string, std::string>> sets;
    long seed = -1;
    bool realtime = false, quiet = false;
    int cycle_timeout_ms = 1000;
};

struct Scenario {
    std::string name, kind, description;
    std::map<std::string, double> checks;
};

const std::vector<std::string> kKinds = {"grasp", "vibration", "transport", "disturbed-transport",
                                         "step-force", "insert", "drop"};

std::string trim(const std::string &s)
{
    size_t a = s.find_first_not_of(" \t\r\n"), b = s.find_last_not_of(" \t\r\n");
    return a == std::string::npos ? "" : s.substr(a, b - a + 1);
}

// A scenario file: "key = value" lines; keys are kind, description, any
// parameter of the schema, or check.* tolerances.
Scenario load_scenario(const std::string &path, Params &params)
{
    std::ifstream f(path);
    if (!f) {
        throw BadInput{"scenario", "cannot read scenario '" + path + "'"};
    }
    Scenario sc;
    sc.name = path.substr(path.find_last_of('/') + 1);
    if (sc.name.size() > 4 && sc.name.substr(sc.name.size() - 4) == ".scn") {
        sc.name.resize(sc.name.size() - 4);
    }
    std::string line;
    int n = 0;
    while (std::getline(f, line)) {
        ++n;
        auto hash = line.find('#');
        if (hash != std::string::npos) {
            line.resize(hash);
        }
        line = trim(line);
        if (line.empty()) {
            continue;
        }
        auto eq = line.find('=');
        const std::string where = path + ":" + std::to_string(n) + ": ";
        if (eq == std::string::npos) {
            throw BadInput{line, where + "expected 'key = value', got '" + line + "'"};
        }
        std::string key = trim(line.substr(0, eq)), value = trim(line.substr(eq + 1));
        if (key == "kind") {
            if (std::find(kKinds.begin(), kKinds.end(), value) == kKinds.end()) {
                throw BadInput{key, where + "unknown kind '" + value + "'"};
            }
            sc.kind = value;
        } else if (key == "description") {
            sc.description = value;
        } else if (key.rfind("check.", 0) == 0) {
            char *end = nullptr;
            double v = std::strtod(value.c_str(), &end);
            if (value.empty() || *end) {
                throw BadInput{key, where + "'" + key + "' needs a number, got '" + value + "'"};
            }
            sc.checks[key.substr(6)] = v;
        } else {
            try {
                params.set(key, value);
            } catch (const ParamError &e) {
                throw BadInput{e.key, where + e.message};
            }
        }
    }
    if (sc.kind.empty()) {
        throw BadInput{"kind", path + ": no 'kind = ...' line"};
    }
    return sc;
}

// Gaussian noise from a seeded generator (Box-Muller on the raw 64-bit
// stream, so the numbers do not depend on the C++ library's distributions).
class Noise {
public:
    explicit Noise(uint64_t seed) : g_(seed) {}
    double normal()
    {
        if (have_) {
            have_ = false;
            return spare_;
        }
        double u1 = ((g_() >> 11) + 0.5) * (1.0 / 9007199254740992.0);
        double u2 = ((g_() >> 11) + 0.5) * (1.0 / 9007199254740992.0);
        double r = std::sqrt(-2.0 * std::log(u1));
        spare_ = r * std::sin(2 * M_PI * u2);
        have_ = true;
        return r * std::cos(2 * M_PI * u2);
    }

private:
    std::mt19937_64 g_;
    bool have_ = false;
    double spare_ = 0;
};

hal_can_frame_t frame(uint32_t id, const uint8_t *buf, int n)
{
    hal_can_frame_t f{};
    f.id = id;
    f.dlc = (uint8_t)n;
    std::memcpy(f.data, buf, n);
    return f;
}

// The plant-side nodes: drives (with command timeout) and the sensor node.
class Nodes {
public:
    Nodes(const Params &p, Plant &plant)
        : plant_(plant), noise_((uint64_t)p.get("plant.seed")), scale_(p.get("plant.noise")),
          m_per_count_(p.get("plant.lead") / p.get("plant.enc_cpr")), defl_res_(p.get("plant.defl_res")),
          defl_noise_(p.get("plant.defl_noise")), pos_res_(p.get("plant.pos_res")),
          pos_noise_(p.get("plant.pos_noise")), timeout_((int)p.get("plant.cmd_timeout"))
    {
    }

    std::vector<hal_can_frame_t> sample(int cycle)
    {
        std::vector<hal_can_frame_t> out;
        Truth t = plant_.truth();
        uint8_t buf[8];
        for (int i = 0; i < 2; ++i) {
            long counts = std::lround(t.x[i] / m_per_count_);
            struct tandem_proto_drive1_fb_t d {};
            d.enc_counts = (int32_t)(((counts & 0xFFFFFF) ^ 0x800000) - 0x800000);
            double vel = cycle > 0 ? (counts - last_counts_[i]) * m_per_count_ / kPeriod : 0.0;
            last_counts_[i] = counts;
            d.velocity = (int16_t)std::clamp(std::lround(vel / 1e-4), -32768L, 32767L);
            d.current = (int16_t)std::clamp(std::lround(t.current[i] / 0.004), -2048L, 2047L);
            d.enabled = enabled_[i];
            d.timeout = timed_out_[i];
            d.limited = limited_[i];
            d.alive = alive_[i];
            alive_[i] = (alive_[i] + 1) & 0xF;
            int n = tandem_proto_drive1_fb_pack(buf, &d, sizeof buf);
            out.push_back(frame(i == 0 ? TANDEM_PROTO_DRIVE1_FB_FRAME_ID : TANDEM_PROTO_DRIVE2_FB_FRAME_ID, buf, n));
        }
        struct tandem_proto_sensors_t s {};
        auto quant = [](double v, double res) { return std::round(v / res) * res; };
        double d1 = quant(t.defl[0] + scale_ * defl_noise_ * noise_.normal(), defl_res_);
        double d2 = quant(t.defl[1] + scale_ * defl_noise_ * noise_.normal(), defl_res_);
        double xm = quant(t.x_m + scale_ * pos_noise_ * noise_.normal(), pos_res_);
        s.defl1 = (int16_t)std::clamp(std::lround(d1 / 1e-6), -32768L, 32767L);
        s.defl2 = (int16_t)std::clamp(std::lround(d2 / 1e-6), -32768L, 32767L);
        s.payload_pos = (int32_t)std::clamp(std::lround(xm / 1e-6), -524288L, 524287L);
        s.payload_present = t.present;
        s.defl_ok = 1;
        s.pos_ok = 1;
        s.alive = sens_alive_;
        sens_alive_ = (sens_alive_ + 1) & 0xF;
        int n = tandem_proto_sensors_pack(buf, &s, sizeof buf);
        out.push_back(frame(TANDEM_PROTO_SENSORS_FRAME_ID, buf, n));
        if (cycle % 100 == 50) {  // heartbeats at 10 Hz: state 1 = enabled, fault 1 = command timeout
            for (int i = 0; i < 2; ++i) {
                struct tandem_proto_hb_drive1_t hb {(uint8_t)(enabled_[i] ? 1 : 0), (uint8_t)(timed_out_[i] ? 1 : 0)};
                n = tandem_proto_hb_drive1_pack(buf, &hb, sizeof buf);
                out.push_back(frame(i == 0 ? TANDEM_PROTO_HB_DRIVE1_FRAME_ID : TANDEM_PROTO_HB_DRIVE2_FRAME_ID, buf, n));
            }
            struct tandem_proto_hb_sensors_t hs {1, 0};
            n = tandem_proto_hb_sensors_pack(buf, &hs, sizeof buf);
            out.push_back(frame(TANDEM_PROTO_HB_SENSORS_FRAME_ID, buf, n));
        }
        return out;
    }

    // A command frame arrived this cycle (applied from the next cycle boundary).
    void command(const struct tandem_proto_drive_cmd_t &c)
    {
        pending_ = c;
        have_pending_ = true;
    }

    // Cycle boundary: the drives take the command that arrived, or count a
    // silent cycle and disable themselves after the timeout. Returns the
    // axes that timed out just now.
    int boundary()
    {
        int newly = 0;
        if (have_pending_) {
            silent_ = 0;
            double amps[2] = {pending_.current1 * 1e-3, pending_.current2 * 1e-3};
            bool en[2] = {pending_.enable1 != 0, pending_.enable2 != 0};
            for (int i = 0; i < 2; ++i) {
                timed_out_[i] = false;
                enabled_[i] = en[i];
                limited_[i] = std::fabs(amps[i]) > limit_;
                plant_.command(i, amps[i], en[i]);
            }
            have_pending_ = false;
        } else if (++silent_ >= timeout_) {
            for (int i = 0; i < 2; ++i) {
                if (!timed_out_[i]) {
                    newly |= 1 << i;
                }
                timed_out_[i] = true;
                enabled_[i] = false;
                plant_.command(i, 0, false);
            }
        }
        return newly;
    }
    void set_limit(double l) { limit_ = l; }
    bool enabled(int i) const { return enabled_[i]; }

private:
    Plant &plant_;
    Noise noise_;
    double scale_, m_per_count_, defl_res_, defl_noise_, pos_res_, pos_noise_;
    int timeout_;
    long last_counts_[2] = {0, 0};
    uint8_t alive_[2] = {0, 0}, sens_alive_ = 0;
    bool enabled_[2] = {false, false}, timed_out_[2] = {false, false}, limited_[2] = {false, false};
    struct tandem_proto_drive_cmd_t pending_ {};
    bool have_pending_ = false;
    int silent_ = 0;
    double limit_ = 5;
};

// A tiny JSON object writer (numbers, strings, booleans, nested objects).
class Json {
public:
    Json &num(const std::string &k, double v)
    {
        char b[64];
        if (std::isfinite(v)) {
            std::snprintf(b, sizeof b, "%.9g", v);
        } else {
            std::snprintf(b, sizeof b, "null");
        }
        return raw(k, b);
    }
    Json &str(const std::string &k, const std::string &v)
    {
        std::string e = "\"";
        for (char c : v) {
            if (c == '"' || c == '\\') {
                e += '\\';
            }
            e += c == '\n' ? ' ' : c;
        }
        return raw(k, e + "\"");
    }
    Json &boolean(const std::string &k, bool v) { return raw(k, v ? "true" : "false"); }
    Json &obj(const std::string &k, const Json &o) { return raw(k, o.text()); }
    Json &pair(const std::string &k, double a, double b)
    {
        char t[96];
        std::snprintf(t, sizeof t, "[%.9g, %.9g]", a, b);
        return raw(k, t);
    }
    std::string text() const { return "{" + body_ + "}"; }

private:
    Json &raw(const std::string &k, const std::string &v)
    {
        if (!body_.empty()) {
            body_ += ", ";
        }
        body_ += "\"" + k + "\": " + v;
        return *this;
    }
    std::string body_;
};

struct Sample {
    double t;
    Truth truth;
    fw_trace_t trace;
    bool have_trace;
};

double nano(int64_t v) { return v * 1e-9; }

class Runner {
public:
    Runner(const Options &o, Params &p, const Scenario &sc) : o_(o), p_(p), sc_(sc), log_(o.log) {}

    int run();

private:
    void host_cmd(int op, int index, const std::string &value_text);
    void param_write(const std::string &name, const std::string &value_text);
    void event(const std::string &kind, const std::string &text);
    void log_frame(const hal_can_frame_t &f, int dir);
    void schedule_action(int cycle);
    void analyse(Json &figs, bool &passed, std::vector<std::string> &lines);
    void check(bool ok, const std::string &what, std::vector<std::string> &lines, bool &passed)
    {
        lines.push_back(std::string(ok ? "  ok    " : "  FAIL  ") + what);
        passed = passed && ok;
    }
    double chk(const std::string &k, double def) const
    {
        auto it = sc_.checks.find(k);
        return it == sc_.checks.end() ? def : it->second;
    }

    const Options &o_;
    Params &p_;
    const Scenario &sc_;
    LcmLog log_;
    std::unique_ptr<Link> link_;
    std::vector<hal_can_frame_t> outbox_;
    std::vector<Sample> rec_;
    int seq_ = 0;
    int64_t utime_ = 0;
    int hold_cycle_ = -1, action_cycle_ = -1, end_cycle_ = -1, fault_cycle_ = -1, drop_cycle_ = -1;
    int missed_ = 0, timeout_cycle_ = -1;
    int last_mode_ = -1;
    std::vector<std::string> refusals_;
    double insert_target_ = 0;
    bool stand_removed_ = false;
    bool killed_ = false;
};

void Runner::log_frame(const hal_can_frame_t &f, int dir)
{
    tandem::can_frame_t cf;
    cf.utime = utime_;
    cf.id = (int32_t)f.id;
    cf.dlc = (int8_t)f.dlc;
    std::memset(cf.data, 0, 8);
    std::memcpy(cf.data, f.data, f.dlc);
    cf.dir = (int8_t)dir;  // 0 sent by the HIL, 1 from the controller
    log_.write("TANDEM_CAN", utime_, cf);
}

void Runner::event(const std::string &kind, const std::string &text)
{
    tandem::event_t e;
    e.utime = utime_;
    e.kind = kind;
    e.text = text;
    log_.write("TANDEM_EVENT", utime_, e);
    if (!o_.quiet) {
        std::printf("  t=%7.3f s  %-8s %s\n", utime_ * 1e-6, kind.c_str(), text.c_str());
    }
}

void Runner::host_cmd(int op, int index, const std::string &value_text)
{
    int32_t m = 0;
    int8_t e = 0;
    if (!decimal_parse(value_text.c_str(), &m, &e)) {
        throw std::runtime_error("not a number: " + value_text);
    }
    struct tandem_proto_host_cmd_t c {};
    c.opcode = (uint8_t)op;
    c.seq = (uint8_t)(seq_++ & 0xF);
    c.index = (uint8_t)index;
    c.exp10 = e;
    c.mantissa = m;
    uint8_t buf[8];
    int n = tandem_proto_host_cmd_pack(buf, &c, sizeof buf);
    outbox_.push_back(frame(TANDEM_PROTO_HOST_CMD_FRAME_ID, buf, n));
}

void Runner::param_write(const std::string &name, const std::string &value_text)
{
    for (const auto &pi : tandem_params_all) {
        if (name == pi.name && pi.fw_index >= 0) {
            host_cmd(OP_PARAM_WRITE, pi.fw_index, value_text);
            return;
        }
    }
    throw std::runtime_error("not a firmware parameter: " + name);
}

std::string dec(double v)
{
    char b[64];
    std::snprintf(b, sizeof b, "%.9g", v);
    return b;
}

void Runner::schedule_action(int cycle)
{
    action_cycle_ = cycle;
    const std::string &k = sc_.kind;
    double window = 1.0;
    if (k == "grasp") {
        event("scenario", "hold the grasp");
    } else if (k == "vibration") {
        host_cmd(OP_STEP, 0, dec(-p_.get("scenario.disturbance")));
        event("scenario", "payload disturbed " + dec(p_.get("scenario.disturbance") * 1e3) + " mm from its target");
        window = 1.0;
    } else if (k == "transport" || k == "disturbed-transport") {
        if (k == "disturbed-transport") {
            host_cmd(OP_STEP, 0, dec(-p_.get("scenario.disturbance")));
        }
        host_cmd(OP_MOVE, 0, dec(p_.get("scenario.distance")));
        event("scenario", "move " + dec(p_.get("scenario.distance")) + " m in " + dec(p_.get("scenario.duration")) +
                              " s, transitions " + dec(p_.get("scenario.transition")) + " s");
        window = p_.get("scenario.duration") + 0.6;
    } else if (k == "step-force") {
        window = p_.get("scenario.hold");
    } else if (k == "insert") {
        const double kpm = p_.get("model.M") * p_.get("ctl.kpmd");
        const double contact = p_.get("plant.wall_x") - p_.get("plant.payload_width") / 2;
        const double x0 = nano(rec_.back().trace.x_md);
        const double press = p_.get("scenario.force") * (1 / kpm + 1 / p_.get("plant.wall_k"));
        insert_target_ = contact + press;
        host_cmd(OP_INSERT, 0, dec(insert_target_ - x0));
        event("scenario", "insert: target " + dec(insert_target_) + " m, wall contact at " + dec(contact) + " m");
        window = p_.get("scenario.duration") + p_.get("scenario.hold");
    } else if (k == "drop") {
        param_write("ctl.f_in", dec(p_.get("scenario.f_drop")));
        event("scenario", "squeeze lowered to " + dec(p_.get("scenario.f_drop")) + " N, below the friction limit");
        window = 1.5;
    }
    end_cycle_ = cycle + (int)std::lround(window / kPeriod);
}

int Runner::run()
{
    // the firmware's parameters: the run's ctl.* and model.* values
    const std::string params_path = write_temp_file("tandem_fw_params", p_.firmware_file_text());

    Plant plant(p_);
    Nodes nodes(p_, plant);
    nodes.set_limit(p_.get("plant.current_limit"));
    LinkOptions lo{o_.bus, o_.numeric, o_.firmware_dir, params_path};
    link_ = open_link(lo);
    if (!link_->wait_boot(10000)) {
        throw std::runtime_error("the controller did not come up on bus '" + o_.bus + "' within 10 s");
    }

    {
        tandem::params_t pm;
        pm.utime = 0;
        for (const auto &n : p_.names()) {
            pm.names.push_back(n);
            pm.values.push_back(p_.get(n));
        }
        pm.n = (int32_t)pm.names.size();
        log_.write("TANDEM_PARAMS", 0, pm);
    }
    event("scenario", sc_.name + " (" + sc_.kind + "): " + sc_.description);

    const double kill_at = p_.get("scenario.kill_at");
    const int max_cycles = 20000;
    auto wall0 = std::chrono::steady_clock::now();
    int cycle = 0;
    bool gave_up = false;
    for (; cycle < max_cycles; ++cycle) {
        utime_ = (int64_t)cycle * 1000;
        if (o_.realtime) {
            std::this_thread::sleep_until(wall0 + std::chrono::microseconds(utime_));
        }
        if (kill_at >= 0 && !killed_ && cycle * kPeriod >= kill_at) {
            link_->kill_firmware();
            killed_ = true;
            event("fault", "firmware process killed (scenario.kill_at)");
        }
        // scenario host
        if (cycle == 10) {
            host_cmd(OP_MODE, 0, "2");
            event("scenario", "grasp requested");
        }
        if (hold_cycle_ >= 0 && !stand_removed_ && cycle >= hold_cycle_ + 200) {
            plant.remove_stand();
            stand_removed_ = true;
            event("scenario", "stand removed: friction alone holds the payload");
        }
        if (hold_cycle_ >= 0 && action_cycle_ < 0 && cycle >= hold_cycle_ + 500) {
            schedule_action(cycle);
        }
        if (sc_.kind == "step-force" && cycle == action_cycle_) {
            plant.set_external_force(p_.get("scenario.force"));
            event("scenario", "external force " + dec(p_.get("scenario.force")) + " N on the payload (the controller is not told)");
        }
        if (hold_cycle_ < 0 && cycle > 4000) {
            event("fault", "the grasp did not reach HOLD within 4 s");
            gave_up = true;
            break;
        }
        if (end_cycle_ >= 0 && cycle >= end_cycle_) {
            break;
        }
        // cycle: host frames, SYNC, feedback
        std::vector<hal_can_frame_t> tx = outbox_;
        outbox_.clear();
        uint8_t buf[8];
        struct tandem_proto_sync_t s {(uint8_t)(cycle & 0xFF)};
        tx.push_back(frame(TANDEM_PROTO_SYNC_FRAME_ID, buf, tandem_proto_sync_pack(buf, &s, sizeof buf)));
        for (auto &f : nodes.sample(cycle)) {
            tx.push_back(f);
        }
        for (auto &f : tx) {
            link_->send(f);
            log_frame(f, 0);
        }
        std::vector<hal_can_frame_t> rx;
        fw_trace_t tr{};
        bool got = link_->firmware_gone() ? false : link_->wait_command(rx, tr, o_.cycle_timeout_ms);
        for (auto &f : rx) {
            log_frame(f, 1);
            if (f.id == TANDEM_PROTO_DRIVE_CMD_FRAME_ID) {
                struct tandem_proto_drive_cmd_t c;
                if (tandem_proto_drive_cmd_unpack(&c, f.data, f.dlc) == 0) {
                    nodes.command(c);
                }
            } else if (f.id == TANDEM_PROTO_HOST_REPLY_FRAME_ID) {
                struct tandem_proto_host_reply_t r;
                if (tandem_proto_host_reply_unpack(&r, f.data, f.dlc) == 0 && r.status != 0) {
                    static const char *limits[] = {"none", "pad 1 push", "pad 2 push", "friction", "plan"};
                    std::string what = "host command " + std::to_string(r.opcode) + " refused, status " +
                                       std::to_string(r.status);
                    if (r.status >= 16) {
                        what += ": " + std::string(limits[r.status - 15 < 5 ? r.status - 15 : 0]) + " limit short by " +
                                dec(r.mantissa * std::pow(10.0, r.exp10)) + (r.status == 19 ? " s" : " N");
                    }
                    refusals_.push_back(what);
                    event("refused", what);
                }
            }
        }
        if (!got) {
            ++missed_;
            if (missed_ == 1) {
                event("fault", "no command from the controller in cycle " + std::to_string(cycle));
            }
        }
        // physics over [t_n, t_n+1] with the command that arrived last cycle, then the new one
        plant.step(kPeriod);
        int newly = nodes.boundary();
        if (newly && timeout_cycle_ < 0) {
            timeout_cycle_ = cycle;
            event("fault", "drives heard no command for " + dec(p_.get("plant.cmd_timeout")) +
                               " cycles and disabled themselves");
        }
        Truth t = plant.truth();
        rec_.push_back({(cycle + 1) * kPeriod, t, tr, got});
        if (t.dropped && drop_cycle_ < 0) {
            drop_cycle_ = cycle;
            event("plant", "payload dropped");
        }
        if (got && tr.mode != last_mode_) {
            std::string text = std::string("controller mode ") + kModeNames[tr.mode & 7];
            if (tr.mode == 7) {
                text += std::string(" (") + kFaultNames[tr.fault < 5 ? tr.fault : 0] + ")";
                if (fault_cycle_ < 0) {
                    fault_cycle_ = cycle;
                }
            }
            event("mode", text);
            last_mode_ = tr.mode;
            if (tr.mode == 3 && hold_cycle_ < 0) {
                hold_cycle_ = cycle;
            }
        }
        // logs
        const int64_t ut = utime_ + 1000;
        if (got) {
            tandem::ctl_state_t c;
            c.utime = ut;
            c.cycle = (int32_t)tr.cycle;
            c.mode = (int8_t)tr.mode;
            c.fault = (int8_t)tr.fault;
            c.saturated = (int8_t)tr.flags;
            c.unknown_ids = (int32_t)tr.unknown_ids;
            c.bad_dlcs = (int32_t)tr.bad_dlcs;
#define COPY(n) c.n = nano(tr.n);
            FW_TRACE_FIELDS(COPY)
#undef COPY
            log_.write("TANDEM_CTL", ut, c);
        }
        tandem::truth_t tt;
        tt.utime = ut;
        tt.cycle = cycle;
        tt.x_m = t.x_m;
        tt.v_m = t.v_m;
        tt.z_m = t.z_m;
        tt.x1 = t.x[0];
        tt.x2 = t.x[1];
        tt.v1 = t.v[0];
        tt.v2 = t.v[1];
        tt.defl1 = t.defl[0];
        tt.defl2 = t.defl[1];
        tt.f1 = t.f[0];
        tt.f2 = t.f[1];
        tt.n1 = t.n[0];
        tt.n2 = t.n[1];
        tt.i1 = t.current[0];
        tt.i2 = t.current[1];
        tt.f_wall = t.f_wall;
        tt.f_ext = t.f_ext;
        tt.dropped = t.dropped;
        tt.drive1_enabled = nodes.enabled(0);
        tt.drive2_enabled = nodes.enabled(1);
        log_.write("TANDEM_TRUTH", ut, tt);
        if (timeout_cycle_ >= 0 && cycle > timeout_cycle_ + 200) {
            break;  // the drives are off; nothing more to learn
        }
    }
    const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    int fw_status = link_->finish();
    std::remove(params_path.c_str());

    Json figs;
    bool passed = !gave_up && missed_ == 0;
    std::vector<std::string> lines;
    if (!gave_up && action_cycle_ >= 0) {
        analyse(figs, passed, lines);
    }
    if (missed_ > 0) {
        lines.push_back("  FAIL  the controller missed " + std::to_string(missed_) + " cycles" +
                        (timeout_cycle_ >= 0 ? "; the drives timed out at cycle " + std::to_string(timeout_cycle_) +
                                                   " (" + dec(p_.get("plant.cmd_timeout")) + "-cycle timeout)"
                                             : ""));
    }
    double min_pad = 1e9;
    int from = hold_cycle_ >= 0 ? hold_cycle_ : 0;
    int to = drop_cycle_ >= 0 ? std::max(from, drop_cycle_ - 200) : (int)rec_.size();
    for (int i = from; i < to && i < (int)rec_.size(); ++i) {
        min_pad = std::min({min_pad, rec_[i].truth.n[0], rec_[i].truth.n[1]});
    }
    if (min_pad > 1e8) {
        min_pad = 0;
    }
    const bool dropped = drop_cycle_ >= 0;
    if (sc_.kind != "drop" && dropped) {
        lines.push_back("  FAIL  the payload was dropped");
        passed = false;
    }
    Json rep;
    rep.str("scenario", sc_.name)
        .str("kind", sc_.kind)
        .boolean("passed", passed)
        .str("numeric", o_.numeric)
        .str("bus", o_.bus)
        .num("sim_s", rec_.size() * kPeriod)
        .num("wall_s", wall_s)
        .num("cycles", (double)rec_.size())
        .num("missed_cycles", missed_)
        .boolean("payload_dropped", dropped)
        .num("min_pad_force_n", min_pad)
        .num("drive_timeout_cycle", timeout_cycle_)
        .num("firmware_exit", fw_status)
        .str("final_mode", last_mode_ >= 0 ? kModeNames[last_mode_ & 7] : "none")
        .obj("figures", figs);
    if (!refusals_.empty()) {
        rep.str("refusals", refusals_.front());
    }
    if (!o_.report.empty()) {
        std::ofstream(o_.report) << rep.text() << "\n";
    }
    std::printf("\n%s: %s  (%s build, bus %s)\n", sc_.name.c_str(), passed ? "PASSED" : "FAILED", o_.numeric.c_str(),
                o_.bus.c_str());
    std::printf("  %.3f s simulated in %.3f s wall, %zu cycles, %d missed, payload %s, min pad force %.2f N\n",
                rec_.size() * kPeriod, wall_s, rec_.size(), missed_, dropped ? "DROPPED" : "held", min_pad);
    for (auto &l : lines) {
        std::printf("%s\n", l.c_str());
    }
    if (gave_up || missed_ > 0) {
        return 3;
    }
    return passed ? 0 : 1;
}

void Runner::analyse(Json &figs, bool &passed, std::vector<std::string> &lines)
{
    const int a = action_cycle_ + 1;  // first cycle the action acts on
    const int b = (int)rec_.size();
    auto slice = [&](int from, int to, const std::function<double(const Sample &)> &f) {
        std::vector<double> v;
        for (int i = std::max(0, from); i < std::min(to, b); ++i) {
            v.push_back(f(rec_[i]));
        }
        return v;
    };
    const double M = p_.get("model.M");
    const double kpmd = p_.get("ctl.kpmd");
    double alpha = p_.get("ctl.alloc");
    if (alpha < 0) {
        alpha = p_.get("model.k1") / (p_.get("model.k1") + p_.get("model.k2"));
    }
    double alpha_fb = p_.get("ctl.alloc_fb") < -1.5 ? alpha : p_.get("ctl.alloc_fb");
    const double f_in = p_.get("ctl.f_in");
    auto internal = [&](const Sample &s) { return (1 - alpha) * s.truth.f[0] - alpha * s.truth.f[1]; };
    char b1[256];
    const std::string &k = sc_.kind;

    if (k == "grasp") {
        auto fin = slice(a, b, internal);
        double dev = 0;
        for (double x : fin) {
            dev = std::max(dev, std::fabs(x - f_in));
        }
        double z0 = rec_[a].truth.z_m, z1 = rec_[b - 1].truth.z_m;
        figs.num("internal_force_n", mean_tail(fin, 200)).num("internal_force_max_dev_n", dev).num("payload_creep_m", z1 - z0);
        std::snprintf(b1, sizeof b1, "internal force %.3f N (target %.3f N), max deviation %.3f N <= %.0f %%",
                      mean_tail(fin, 200), f_in, dev, 100 * chk("internal_force_rel", 0.05));
        check(dev <= chk("internal_force_rel", 0.05) * f_in, b1, lines, passed);
        std::snprintf(b1, sizeof b1, "payload creep %.2e m over the hold (<= 1e-4 m)", z1 - z0);
        check(std::fabs(z1 - z0) <= 1e-4, b1, lines, passed);
    }

    if (k == "vibration" || k == "disturbed-transport") {
        const Sample &s0 = rec_[a];
        DesignedSystem ds{kpmd, p_.get("ctl.kvmd"), {p_.get("ctl.kp1d"), p_.get("ctl.kp2d")},
                          {p_.get("ctl.kv1d"), p_.get("ctl.kv2d")}, {p_.get("model.k1"), p_.get("model.k2")}, M};
        // initial errors as the controller computed them at the disturbance
        ErrorState x0{nano(s0.trace.e_m), nano(s0.trace.de_m), {nano(s0.trace.e1), nano(s0.trace.e2)},
                      {nano(s0.trace.de1), nano(s0.trace.de2)}};
        int n = k == "vibration" ? b - a : std::min(b - a, 600);
        auto des = simulate_designed(ds, x0, kPeriod, n);
        std::vector<double> em_des, e1_des, e2_des;
        for (auto &x : des) {
            em_des.push_back(x.e);
            e1_des.push_back(x.ei[0]);
            e2_des.push_back(x.ei[1]);
        }
        auto em = slice(a, a + n, [](const Sample &s) { return nano(s.trace.x_md) - s.truth.x_m; });
        auto e1 = slice(a, a + n, [](const Sample &s) { return nano(s.trace.x1d) - s.truth.x[0]; });
        auto e2 = slice(a, a + n, [](const Sample &s) { return nano(s.trace.x2d) - s.truth.x[1]; });
        // read off a 5 ms centred average (sensor noise is ~1 um against a 2 % band of
        // ~7 um on the arms); the designed responses pass through the same filter
        const int w = (int)chk("settle_filter_samples", 5);
        double ps = settling_time(smooth(em, w), kPeriod), ps_exp = settling_time(smooth(em_des, w), kPeriod);
        double as = std::max(settling_time(smooth(e1, w), kPeriod), settling_time(smooth(e2, w), kPeriod));
        double as_exp = std::max(settling_time(smooth(e1_des, w), kPeriod), settling_time(smooth(e2_des, w), kPeriod));
        figs.num("settle_filter_ms", w * kPeriod * 1e3);
        const double tol = chk("settle_rel", 0.15);
        figs.num("payload_settle_s", ps)
            .num("expected_payload_settle_s", ps_exp)
            .num("arm_settle_s", as)
            .num("expected_arm_settle_s", as_exp)
            .num("initial_payload_error_m", x0.e)
            .num("initial_arm_error_m", std::max(std::fabs(x0.ei[0]), std::fabs(x0.ei[1])));
        std::snprintf(b1, sizeof b1, "payload settles in %.1f ms, designed %.1f ms (within %.0f %%)", ps * 1e3,
                      ps_exp * 1e3, tol * 100);
        check(std::fabs(ps - ps_exp) <= tol * ps_exp, b1, lines, passed);
        std::snprintf(b1, sizeof b1, "arms settle in %.1f ms, designed %.1f ms (within %.0f %%)", as * 1e3, as_exp * 1e3,
                      tol * 100);
        if (k == "vibration") {
            check(std::fabs(as - as_exp) <= tol * as_exp, b1, lines, passed);
        } else {
            // while the move's blends run, their jerk keeps the arm errors at a few um:
            // more than 2 % of the initial error, so the arm figure is reported, not judged
            std::snprintf(b1, sizeof b1, "arms settle in %.1f ms, designed %.1f ms (reported, not judged)", as * 1e3,
                          as_exp * 1e3);
            lines.push_back(std::string("  info  ") + b1);
        }
    }

    if (k == "transport" || k == "disturbed-transport") {
        const int settle = k == "disturbed-transport" ? (int)std::lround(0.35 / kPeriod) : 0;
        const int move_end = a + (int)std::lround(p_.get("scenario.duration") / kPeriod);
        auto err = slice(a + settle, move_end + 500, [](const Sample &s) { return s.truth.x_m - nano(s.trace.x_md); });
        auto fin = slice(a, move_end + 500, internal);
        double dev = 0;
        for (double x : fin) {
            dev = std::max(dev, std::fabs(x - f_in));
        }
        auto resid = slice(move_end + 100, move_end + 500, [](const Sample &s) { return s.truth.x_m - nano(s.trace.x_md); });
        double mx = max_abs(err);
        figs.num("max_tracking_error_m", mx)
            .num("rms_tracking_error_m", rms(err))
            .num("internal_force_max_dev_n", dev)
            .num("residual_vibration_m", max_abs(resid))
            .num("final_position_m", rec_[b - 1].truth.x_m);
        const double tol = chk("max_tracking_error_m", 2e-4);
        std::snprintf(b1, sizeof b1, "max tracking error %.1f um (<= %.0f um)%s", mx * 1e6, tol * 1e6,
                      settle ? " after the disturbance settles" : "");
        check(mx <= tol, b1, lines, passed);
        std::snprintf(b1, sizeof b1, "internal force deviation %.3f N (<= %.0f %% of %.1f N)", dev,
                      100 * chk("internal_force_rel", 0.10), f_in);
        check(dev <= chk("internal_force_rel", 0.10) * f_in, b1, lines, passed);
    }

    if (k == "step-force") {
        const double F = p_.get("scenario.force");
        auto dx = slice(b - 500, b, [](const Sample &s) { return s.truth.x_m - nano(s.trace.x_md); });
        auto d1 = slice(b - 500, b, [](const Sample &s) { return s.truth.defl[0]; });
        auto d2 = slice(b - 500, b, [](const Sample &s) { return s.truth.defl[1]; });
        const double dev = mean_tail(dx, 500), dev_exp = F / (M * kpmd);
        // at rest the arms carry F_md = -F between them by the feedback share
        const double f1 = alpha_fb * (-F) + f_in, f2 = (1 - alpha_fb) * (-F) - f_in;
        const double d1_exp = f1 / p_.get("model.k1"), d2_exp = f2 / p_.get("model.k2");
        figs.num("steady_deviation_m", dev)
            .num("expected_deviation_m", dev_exp)
            .pair("spring_deflection_m", mean_tail(d1, 500), mean_tail(d2, 500))
            .pair("expected_spring_deflection_m", d1_exp, d2_exp)
            .num("spring_deflection1_m", mean_tail(d1, 500))
            .num("spring_deflection2_m", mean_tail(d2, 500))
            .num("expected_spring_deflection1_m", d1_exp)
            .num("expected_spring_deflection2_m", d2_exp);
        const double tol = chk("deviation_rel", 0.03), tol_d = chk("deflection_rel", 0.03);
        std::snprintf(b1, sizeof b1, "steady deviation %.4f mm, F/(M K_pmd) = %.4f mm (within %.0f %%)", dev * 1e3,
                      dev_exp * 1e3, tol * 100);
        check(std::fabs(dev - dev_exp) <= tol * std::fabs(dev_exp), b1, lines, passed);
        std::snprintf(b1, sizeof b1, "spring deflections %.4f / %.4f mm, expected %.4f / %.4f mm (within %.0f %%)",
                      mean_tail(d1, 500) * 1e3, mean_tail(d2, 500) * 1e3, d1_exp * 1e3, d2_exp * 1e3, tol_d * 100);
        check(std::fabs(mean_tail(d1, 500) - d1_exp) <= tol_d * std::fabs(d1_exp) &&
                  std::fabs(mean_tail(d2, 500) - d2_exp) <= tol_d * std::fabs(d2_exp),
              b1, lines, passed);
    }

    if (k == "insert") {
        auto fw = slice(b - 500, b, [](const Sample &s) { return -s.truth.f_wall; });
        const double kpm = M * kpmd, kw = p_.get("plant.wall_k");
        const double contact = p_.get("plant.wall_x") - p_.get("plant.payload_width") / 2;
        const double xmd = nano(rec_[b - 1].trace.x_md);
        const double f_exp = kpm * (xmd - contact) / (1 + kpm / kw);
        const double f = mean_tail(fw, 500);
        figs.num("contact_force_n", f).num("expected_contact_force_n", f_exp).num("target_m", xmd).num("contact_m", contact);
        const double tol = chk("contact_force_rel", 0.10);
        std::snprintf(b1, sizeof b1, "contact force %.3f N, set compliance gives %.3f N (within %.0f %%)", f, f_exp,
                      tol * 100);
        check(std::fabs(f - f_exp) <= tol * std::fabs(f_exp), b1, lines, passed);
    }

    if (k == "drop") {
        const bool detected = fault_cycle_ >= 0;
        figs.boolean("drop_detected", detected)
            .num("detection_delay_s", detected && drop_cycle_ >= 0 ? (fault_cycle_ - drop_cycle_) * kPeriod : NAN);
        check(drop_cycle_ >= 0, "the payload slipped and fell (squeeze below the friction limit)", lines, passed);
        check(detected && rec_.back().trace.fault == 1,
              "the controller detected the lost grasp and went to FAULT (payload lost)", lines, passed);
    } else if (fault_cycle_ >= 0) {
        lines.push_back("  FAIL  the controller went to FAULT");
        passed = false;
    }
}

void usage(FILE *o)
{
    std::fprintf(o,
                 "usage: tandem_hil run SCENARIO.scn [options]\n"
                 "       tandem_hil replay LOG.lcm [--numeric float|fixed] [--identical] [--tolerance-pct P]\n"
                 "                         [--candump CAPTURE.log]  (replay a capture; parameters from LOG)\n"
                 "  Runs a scenario on the simulated two-axis testbed against the controller firmware.\n"
                 "  --set KEY=VALUE        override any parameter (repeatable; see firmware/params/params.csv)\n"
                 "  --numeric float|fixed  controller build (default float)\n"
                 "  --bus inproc|hub|hub:HOST:PORT|socketcan:IF   (default hub: a loopback hub this run starts)\n"
                 "  --log FILE.lcm         write the run's LCM log (simulated time stamps)\n"
                 "  --report FILE.json     write the figures as JSON\n"
                 "  --seed N               sensor noise seed (same as --set plant.seed=N)\n"
                 "  --realtime             pace cycles by the wall clock instead of lock-step\n"
                 "  --firmware-dir DIR     where tandem_fw_<numeric> lives (default: beside this program)\n"
                 "  --cycle-timeout-ms N   how long a cycle waits for the controller's command (default 1000)\n"
                 "  --quiet                no event lines\n"
                 "  Exit: 0 passed, 1 figures out of tolerance, 2 bad input, 3 the run broke (missed cycles).\n");
}

}  // namespace
}  // namespace tandem

int main(int argc, char **argv)
{
    using namespace tandem;
    signal(SIGPIPE, SIG_IGN);
    Options o;
    {
        char self[4096];
        ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
        std::string dir = n > 0 ? std::string(self, n) : std::string(argv[0]);
        o.firmware_dir = dir.substr(0, dir.find_last_of('/')) + "/../firmware";
    }
    if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
        usage(stdout);
        return argc < 2 ? 2 : 0;
    }
    if (std::string(argv[1]) == "replay") {
        ReplayOptions ro;
        ro.firmware_dir = o.firmware_dir;
        for (int i = 2; i < argc; ++i) {
            std::string a = argv[i];
            if (a == "--numeric" && i + 1 < argc) {
                ro.numeric = argv[++i];
            } else if (a == "--json" && i + 1 < argc) {
                ro.json = argv[++i];
            } else if (a == "--identical") {
                ro.expect_identical = true;
            } else if (a == "--candump" && i + 1 < argc) {
                ro.candump = argv[++i];
            } else if (a == "--tolerance-pct" && i + 1 < argc) {
                ro.tolerance_pct = std::atof(argv[++i]);
            } else if (a == "--firmware-dir" && i + 1 < argc) {
                ro.firmware_dir = argv[++i];
            } else if (ro.log.empty() && a[0] != '-') {
                ro.log = a;
            } else {
                std::fprintf(stderr, "tandem_hil replay: unknown argument '%s'\n", a.c_str());
                return 2;
            }
        }
        if (ro.log.empty()) {
            std::fprintf(stderr, "usage: tandem_hil replay LOG.lcm [--numeric float|fixed] [--identical] "
                                 "[--tolerance-pct P] [--json FILE]\n");
            return 2;
        }
        try {
            return replay_main(ro);
        } catch (const std::exception &e) {
            std::fprintf(stderr, "tandem_hil replay: %s\n", e.what());
            return 2;
        }
    }
    if (std::string(argv[1]) != "run" || argc < 3) {
        usage(stderr);
        return 2;
    }
    o.scenario_path = argv[2];
    try {
        for (int i = 3; i < argc; ++i) {
            std::string a = argv[i];
            auto need = [&](const char *what) -> std::string {
                if (i + 1 >= argc) {
                    throw BadInput{what, std::string(what) + " needs a value"};
                }
                return argv[++i];
            };
            if (a == "--set") {
                std::string kv = need("--set");
                auto eq = kv.find('=');
                if (eq == std::string::npos) {
                    throw BadInput{kv, "--set wants KEY=VALUE, got '" + kv + "'"};
                }
                o.sets.emplace_back(kv.substr(0, eq), kv.substr(eq + 1));
            } else if (a == "--numeric") {
                o.numeric = need("--numeric");
                if (o.numeric != "float" && o.numeric != "fixed") {
                    throw BadInput{"--numeric", "--numeric is float or fixed, got '" + o.numeric + "'"};
                }
            } else if (a == "--bus") {
                o.bus = need("--bus");
            } else if (a == "--log") {
                o.log = need("--log");
            } else if (a == "--report") {
                o.report = need("--report");
            } else if (a == "--seed") {
                o.sets.emplace_back("plant.seed", need("--seed"));
            } else if (a == "--realtime") {
                o.realtime = true;
            } else if (a == "--quiet") {
                o.quiet = true;
            } else if (a == "--firmware-dir") {
                o.firmware_dir = need("--firmware-dir");
            } else if (a == "--cycle-timeout-ms") {
                o.cycle_timeout_ms = std::atoi(need("--cycle-timeout-ms").c_str());
            } else {
                throw BadInput{a, "unknown option '" + a + "'"};
            }
        }
        Params params;
        Scenario sc = load_scenario(o.scenario_path, params);
        for (auto &kv : o.sets) {
            try {
                params.set(kv.first, kv.second);
            } catch (const ParamError &e) {
                throw BadInput{e.key, "--set: " + e.message};
            }
        }
        // the move the scenario asks for is the controller's move
        params.set_number("ctl.move_duration", params.get("scenario.duration"));
        params.set_number("ctl.move_transition", params.get("scenario.transition"));
        if (params.get("scenario.transition") * 2 > params.get("scenario.duration")) {
            throw BadInput{"scenario.transition", "scenario.transition must be at most half of scenario.duration"};
        }
        params.resolve_model();
        Runner r(o, params, sc);
        return r.run();
    } catch (const BadInput &e) {
        std::fprintf(stderr, "tandem_hil: %s\n", e.message.c_str());
        return 2;
    } catch (const std::exception &e) {
        std::fprintf(stderr, "tandem_hil: %s\n", e.what());
        return 3;
    }
}
