// runner_frames.cpp - what the controller sent: its command goes to the drives, its replies and
// heartbeat tell the HIL what it did.
#include <cmath>

#include "runner.hpp"

#include "param_file.hpp"

extern "C" {
#include "decimal.h"
#include "tandem_params_all.h"
#include "tandem_proto.h"
#include "tandem_proto_meta.h"
}

namespace tandem {

// what the controller sent: its command goes to the drives, its replies and
// heartbeat tell the HIL what it did
bool Runner::on_controller_frame(int cycle, const hal_can_frame_t &f)
{
    const bool command = foreign_.classify(
        f, (uint8_t)((cycle + sync_offset_) & 0xFF), [this](const std::string &t) { log_.event(utime_, "foreign", t); },
        [this](const std::string &t) { event("foreign", t); });
    if (command && o_.rig) {
        return true;  // a rig's drives take it on their own
    } else if (command) {
        struct tandem_proto_drive_cmd_t c;
        if (tandem_proto_drive_cmd_unpack(&c, f.data, f.dlc) == 0 &&
            !faults_.command_lost(cycle, [this](const std::string &t) { log_.event(utime_, "inject", t); })) {
            nodes_.command(c);
        }
    } else if (f.id == TANDEM_PROTO_HOST_REPLY_FRAME_ID || f.id == TANDEM_PROTO_HB_CTRL_FRAME_ID) {
        // taken when its MAC frame follows and checks
        const bool reply = f.id == TANDEM_PROTO_HOST_REPLY_FRAME_ID;
        std::deque<hal_can_frame_t> &waiting = reply ? reply_wait_ : hb_wait_;
        if (waiting.size() == kMacWindow) {
            foreign(reply ? "a HOST_REPLY without its MAC" : "a HB_CTRL without its MAC");
            waiting.pop_front();
        }
        waiting.push_back(f);
    } else if (f.id == TANDEM_PROTO_HOST_REPLY_MAC_FRAME_ID) {
        uint32_t fresh = 0;
        hal_can_frame_t r{};
        if (authentic(f, reply_wait_, "HOST_REPLY", &r, &fresh)) {
            on_reply(cycle, r, fresh);
        }
    } else if (f.id == TANDEM_PROTO_HB_CTRL_MAC_FRAME_ID) {
        uint32_t fresh = 0;
        hal_can_frame_t hb{};
        if (authentic(f, hb_wait_, "HB_CTRL", &hb, &fresh)) {
            if (fresh <= hb_fresh_) {
                foreign("a HB_CTRL replayed (its counter not above the last taken)");
            } else {
                hb_fresh_ = fresh;
                on_heartbeat(cycle, hb);
            }
        }
    }
    return command;
}

bool Runner::authentic(const hal_can_frame_t &mac, std::deque<hal_can_frame_t> &waiting, const char *what,
                       hal_can_frame_t *frame, uint32_t *fresh)
{
    for (size_t i = waiting.size(); i-- > 0;) {
        if (auth_->checks(waiting[i], mac, fresh)) {
            *frame = waiting[i];
            waiting.erase(waiting.begin() + (long)i);
            return true;
        }
    }
    if (waiting.empty()) {
        foreign(std::string("a ") + what + "_MAC with no " + what + " before it");
    } else {
        // the newest has had its MAC frame, and it is not the controller's
        waiting.pop_back();
        foreign(std::string("a ") + what + " whose MAC does not check (not the controller's)");
    }
    return false;
}

// a frame no honest node would send: logged each time, an event the first time (ForeignFrames decides)
void Runner::foreign(const std::string &what)
{
    foreign_.foreign(
        what, [this](const std::string &t) { log_.event(utime_, "foreign", t); },
        [this](const std::string &t) { event("foreign", t); });
}

// a HOST_REPLY: the answer to one of the HIL's commands, or a sign that someone else commands
void Runner::on_reply(int cycle, const hal_can_frame_t &f, uint32_t fresh)
{
    struct tandem_proto_host_reply_t r;
    if (tandem_proto_host_reply_unpack(&r, f.data, f.dlc) != 0) {
        return;
    }
    if (r.status == TANDEM_PROTO_HOST_REPLY_STATUS_NOT_HOST_CHOICE &&
        r.mantissa != std::lround(p_.get("ctl.host_node"))) {
        return;  // the answer to another host's command (it carries that host's id): not ours
    }
    // a reply is the HIL's only where it answers a command the HIL has pending: its sequence number, its
    // opcode and (a parameter's) its index. Any other answers a command someone else sent as the host
    // node; taken (OK), the controller obeyed it, and the run cannot pass on it
    const auto pend = pending_.find(r.seq);
    const bool param_op = r.opcode == TANDEM_PROTO_HOST_CMD_OPCODE_PARAM_WRITE_CHOICE ||
                          r.opcode == TANDEM_PROTO_HOST_CMD_OPCODE_PARAM_READ_CHOICE;
    if (pend == pending_.end() || pend->second.opcode != r.opcode ||
        (param_op && pend->second.index != r.index) || pend->second.fresh != fresh) {
        const char *op = name_or(tandem_proto_host_reply_opcode_name(r.opcode), "?");
        if (r.status == TANDEM_PROTO_HOST_REPLY_STATUS_OK_CHOICE &&
            r.opcode != TANDEM_PROTO_HOST_CMD_OPCODE_PARAM_READ_CHOICE) {
            obeyed_.push_back(strf("%s (seq %d) at cycle %d", op, r.seq, cycle));
            foreign("a command the HIL did not send, obeyed by the controller");
        } else {
            foreign("a HOST_REPLY to a command the HIL did not send");
        }
        return;
    }
    Pending &cmd = pend->second;
    const char *op = name_or(tandem_proto_host_reply_opcode_name(r.opcode), "?");
    const double value = r.mantissa * std::pow(10.0, r.exp10);
    if (r.status == TANDEM_PROTO_HOST_REPLY_STATUS_REFUSAL_AT_CHOICE) {
        // the second reply of a refusal: when along the plan the limit would break
        const std::string what = cmd.refusal + strf(", at %.3f s into the plan", value);
        pending_.erase(r.seq);
        rec_.refusals.push_back(what);
        event("refused", what);
        if (refused_cycle_ < 0) {
            refused_cycle_ = cycle;
        }
        return;
    }
    if (r.status >= TANDEM_PROTO_HOST_REPLY_STATUS_REFUSED_PAD1_PUSH_CHOICE) {
        const char *why = name_or(tandem_proto_host_reply_status_name(r.status), "REFUSED");
        cmd.refusal = std::string("refused: ") + op + " " + dec(cmd.value) + ": " + why;
        if (r.status == TANDEM_PROTO_HOST_REPLY_STATUS_REFUSED_LAW_UNSTABLE_CHOICE) {
            cmd.refusal += " (ctl.law " + dec(p_.get("ctl.law")) + " is unstable on elastic tips: docs/laws.md)";
        } else {
            cmd.refusal += ", short by " + dec(value) +
                           (r.status == TANDEM_PROTO_HOST_REPLY_STATUS_REFUSED_PLAN_CHOICE ? " s" : "");
        }
        return;  // the time follows
    }
    if (r.status != TANDEM_PROTO_HOST_REPLY_STATUS_OK_CHOICE) {
        // not refused by the pre-flight but failed: the run fails
        const std::string what = std::string("host command ") + op + " " + dec(cmd.value) + " failed: " +
                                 name_or(tandem_proto_host_reply_status_name(r.status), "unknown status");
        pending_.erase(r.seq);
        command_errors_.push_back(what);
        event("error", what);
        return;
    }
    const Pending accepted = cmd;
    pending_.erase(r.seq);
    // accepted: the commanded target follows, from the cycle of the reply (the controller
    // answers a move once its grasp check is through, and starts it in that cycle)
    if (accepted.opcode == TANDEM_PROTO_HOST_CMD_OPCODE_MOVE_CHOICE ||
        accepted.opcode == TANDEM_PROTO_HOST_CMD_OPCODE_INSERT_CHOICE) {
        rec_.target.move(cycle, accepted.value, p_.get("ctl.move_duration"), p_.get("ctl.move_transition"));
    } else if (accepted.opcode == TANDEM_PROTO_HOST_CMD_OPCODE_STEP_CHOICE) {
        rec_.target.step(cycle, accepted.value);
    } else if (accepted.opcode == TANDEM_PROTO_HOST_CMD_OPCODE_PARAM_WRITE_CHOICE) {
        // the run's parameters follow what the controller took
        if (const tandem_param_info_t *pi = param_info_at(accepted.index)) {
            p_.set_number(pi->name, accepted.value);
        }
    }
}

// the controller's heartbeat: its mode and fault, as the run's events
void Runner::on_heartbeat(int cycle, const hal_can_frame_t &f)
{
    struct tandem_proto_hb_ctrl_t hb;
    if (tandem_proto_hb_ctrl_unpack(&hb, f.data, f.dlc) != 0 || (hb.state == mode_ && hb.fault == fault_)) {
        return;
    }
    mode_ = hb.state;
    fault_ = hb.fault;
    std::string text = std::string("controller mode ") + name_or(tandem_proto_hb_ctrl_state_name(mode_), "?");
    if (fault_ != TANDEM_PROTO_HB_CTRL_FAULT_NONE_CHOICE) {
        text += std::string(" (") + name_or(tandem_proto_hb_ctrl_fault_name(fault_), "?") + ")";
        if (rec_.fault_cycle < 0) {
            rec_.fault_cycle = cycle;
        }
    }
    event("mode", text);
    if (mode_ == TANDEM_PROTO_HB_CTRL_STATE_HOLD_CHOICE && rec_.hold_cycle < 0) {
        rec_.hold_cycle = cycle;
    }
}

}  // namespace tandem
