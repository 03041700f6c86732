// external.cpp - the pre-flight of a controller the HIL did not start (external.hpp).
#include "external.hpp"

#include <chrono>
#include <cmath>
#include <deque>
#include <vector>

#include "report.hpp"

#include "param_file.hpp"

extern "C" {
#include "ctl_params_gen.h"
#include "decimal.h"
#include "tandem_params_all.h"
#include "tandem_proto.h"
#include "tandem_proto_meta.h"
}

namespace tandem {

namespace {

// A controller with no SYNC master on its bus sends its heartbeat on its own clock once none has come for
// 1.5 s (firmware/app/port.h FW_HB_QUIET_MS), every 100 ms then: 3 s finds one that a run has just left.
constexpr int kFindMs = 3000;
constexpr int kAnswerMs = 500, kTries = 3;  // a request's answer, and how often it is sent before giving up

struct Reply {
    int status = -1, index = 0;
    int32_t mantissa = 0;
    int8_t exp10 = 0;
};

// mantissa * 10^exp10 with the trailing zeros taken out: equal values, equal pairs
std::pair<int64_t, int> normal(int64_t m, int e)
{
    while (m != 0 && m % 10 == 0) {
        m /= 10;
        ++e;
    }
    return {m, m == 0 ? 0 : e};
}

std::string hex32(uint32_t v) { return strf("%08X", v); }

// a firmware table index's parameter name
std::string fw_name(int index)
{
    const tandem_param_info_t *pi = param_info_at(index);
    return pi ? pi->name : "#" + std::to_string(index);
}

class Preflight {
public:
    Preflight(Link &link, const std::string &bus, const BusKey &key, int host, uint32_t start)
        : link_(link), bus_(bus), key_(key), host_(host), seq_((int)(start & 0xF)), fresh_((start >> 4) & 0x3FFFFFFu)
    {
    }

    // frames until `done` says so or ms pass; every frame is looked at (heartbeats kept)
    template <class F> bool wait(int ms, F done)
    {
        const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(ms);
        for (;;) {
            const int left = (int)std::chrono::duration_cast<std::chrono::milliseconds>(
                                 until - std::chrono::steady_clock::now()).count();
            if (left <= 0) {
                return false;
            }
            if (g_stop_signal) {
                throw std::runtime_error("interrupted during the pre-flight (nothing left written)");
            }
            hal_can_frame_t f;
            const int r = link_.recv(f, std::min(left, 50));
            if (r < 0) {
                throw std::runtime_error("the bus '" + bus_ + "' closed during the pre-flight");
            }
            if (r == 1) {
                note(f);
                if (done(f)) {
                    return true;
                }
            }
        }
    }

    bool heard() const { return !hbs_.empty(); }

    // of the heartbeats whose MAC checks under the session, the one with the highest counter (a heartbeat
    // recorded earlier and sent again cannot outrank the controller's latest): its state and fault
    bool heartbeat(uint32_t session, int *mode, int *fault, uint32_t *counter) const
    {
        const FrameAuth auth(key_, session);
        bool found = false;
        for (const auto &h : hbs_) {
            struct tandem_proto_hb_ctrl_t hb;
            uint32_t c = 0;
            if (h.second.id == TANDEM_PROTO_HB_CTRL_MAC_FRAME_ID && auth.checks(h.first, h.second, &c) &&
                tandem_proto_hb_ctrl_unpack(&hb, h.first.data, h.first.dlc) == 0 && (!found || c > *counter)) {
                *mode = hb.state;
                *fault = hb.fault;
                *counter = c;
                found = true;
            }
        }
        return found;
    }

    // a UDS ReadDataByIdentifier (a single frame each way): the data after the DID, or the negative
    // response's code as {0x7F, NRC}
    std::vector<uint8_t> read_did(uint16_t did)
    {
        hal_can_frame_t q{};
        q.id = TANDEM_PROTO_UDS_REQUEST_FRAME_ID;
        q.dlc = 8;
        const uint8_t req[8] = {0x03, 0x22, (uint8_t)(did >> 8), (uint8_t)did, 0xCC, 0xCC, 0xCC, 0xCC};
        std::copy(req, req + 8, q.data);
        std::vector<uint8_t> out;
        for (int k = 0; k < kTries; ++k) {
            link_.send(q);
            if (wait(kAnswerMs, [&](const hal_can_frame_t &f) {
                    if (f.id != TANDEM_PROTO_UDS_RESPONSE_FRAME_ID || f.dlc < 2 || (f.data[0] >> 4) != 0 ||
                        f.data[0] + 1u > f.dlc) {
                        return false;
                    }
                    const uint8_t *d = f.data + 1;
                    const int n = f.data[0];
                    if (n >= 3 && d[0] == 0x7F && d[1] == 0x22) {
                        out = {0x7F, d[2]};
                        return true;
                    }
                    if (n >= 3 && d[0] == 0x62 && d[1] == (uint8_t)(did >> 8) && d[2] == (uint8_t)did) {
                        out.assign(d + 3, d + n);
                        return true;
                    }
                    return false;
                })) {
                return out;
            }
        }
        throw ExternalRefused{strf("no answer to UDS 22 %04X on bus '%s' (%d tries, %d ms each): the node that sends "
                                   "the heartbeat does not speak UDS on 0x%03X/0x%03X", did, bus_.c_str(), kTries,
                                   kAnswerMs, TANDEM_PROTO_UDS_REQUEST_FRAME_ID, TANDEM_PROTO_UDS_RESPONSE_FRAME_ID)};
    }

    // one host command, answered: the session and the freshness learnt on the way (a NOT_AUTHENTICATED reply
    // says the session, a STALE one the last freshness taken; each is believed only where its MAC checks
    // under what it says)
    Reply request(int opcode, int index, int32_t mantissa, int8_t exp10)
    {
        for (int k = 0; k < kTries + 2; ++k) {
            const int seq = seq_++ & 0xF;
            const hal_can_frame_t f = host_cmd_frame(opcode, seq, index, mantissa, exp10, host_);
            const uint32_t fresh = ++fresh_;
            const FrameAuth auth(key_, session_);
            link_.send(f);
            link_.send(auth.mac_frame(f, TANDEM_PROTO_HOST_CMD_MAC_FRAME_ID, fresh));
            Reply got;
            std::deque<hal_can_frame_t> waiting;
            const bool answered = wait(kAnswerMs, [&](const hal_can_frame_t &g) {
                if (g.id == TANDEM_PROTO_HOST_REPLY_FRAME_ID) {
                    struct tandem_proto_host_reply_t r;
                    if (tandem_proto_host_reply_unpack(&r, g.data, g.dlc) == 0 && r.seq == seq &&
                        r.opcode == opcode && r.status == TANDEM_PROTO_HOST_REPLY_STATUS_NO_KEY_CHOICE) {
                        got.status = r.status;  // a controller without a key makes no MAC (docs/protocol.md)
                        return true;
                    }
                    waiting.push_back(g);
                    return false;
                }
                if (g.id != TANDEM_PROTO_HOST_REPLY_MAC_FRAME_ID) {
                    return false;
                }
                for (const auto &w : waiting) {
                    struct tandem_proto_host_reply_t r;
                    if (tandem_proto_host_reply_unpack(&r, w.data, w.dlc) != 0 || r.seq != seq ||
                        r.opcode != opcode) {
                        continue;
                    }
                    // a NOT_AUTHENTICATED reply is made under the session it carries
                    const uint32_t s = r.status == TANDEM_PROTO_HOST_REPLY_STATUS_NOT_AUTHENTICATED_CHOICE
                                           ? (uint32_t)r.mantissa : session_;
                    uint32_t rf = 0;
                    if (FrameAuth(key_, s).checks(w, g, &rf) && rf == fresh) {
                        got = {r.status, r.index, r.mantissa, r.exp10};
                        return true;
                    }
                    ++unchecked_;
                }
                waiting.clear();
                return false;
            });
            if (!answered) {
                continue;  // sent again, with a new freshness
            }
            if (got.status == TANDEM_PROTO_HOST_REPLY_STATUS_NOT_AUTHENTICATED_CHOICE) {
                session_ = (uint32_t)got.mantissa;
            } else if (got.status == TANDEM_PROTO_HOST_REPLY_STATUS_STALE_CHOICE) {
                fresh_ = (uint32_t)got.mantissa;
            } else if (got.status == TANDEM_PROTO_HOST_REPLY_STATUS_NOT_HOST_CHOICE) {
                throw ExternalRefused{strf("the controller does not obey host node %d (its ctl.host_node is another; "
                                           "it is set with the controller's parameters at its start, never over "
                                           "the bus): --set ctl.host_node=N to the node's", host_)};
            } else if (got.status == TANDEM_PROTO_HOST_REPLY_STATUS_NO_KEY_CHOICE) {
                throw ExternalRefused{"the controller has no bus key (it answers NO_KEY): provision the run's key "
                                      "(./tandem key provision) or start it with --key FILE"};
            } else {
                return got;
            }
        }
        if (unchecked_ > 0) {
            throw ExternalRefused{strf("the controller on bus '%s' answers, but none of its %d replies checks under the "
                                       "run's key %s: it was given another key (--key FILE, or provision this one: "
                                       "./tandem key provision)", bus_.c_str(), unchecked_, key_.path.c_str())};
        }
        throw std::runtime_error(strf("the controller on bus '%s' did not answer %s (%d tries, %d ms each)",
                                      bus_.c_str(),
                                      name_or(tandem_proto_host_cmd_opcode_name((uint8_t)opcode), "a command"),
                                      kTries + 2, kAnswerMs));
    }

    uint32_t session() const { return session_; }
    uint32_t fresh() const { return fresh_; }

private:
    void note(const hal_can_frame_t &f)
    {
        if (f.id == TANDEM_PROTO_HB_CTRL_FRAME_ID) {
            hbs_.push_back({f, hal_can_frame_t{}});
            if (hbs_.size() > 16) {
                hbs_.pop_front();
            }
        } else if (f.id == TANDEM_PROTO_HB_CTRL_MAC_FRAME_ID && !hbs_.empty() && hbs_.back().second.id == 0) {
            hbs_.back().second = f;
        }
    }

    Link &link_;
    const std::string &bus_;
    const BusKey &key_;
    int host_;
    int seq_;
    uint32_t session_ = 0, fresh_;
    int unchecked_ = 0;  // replies to a request of ours, by sequence and opcode, whose MAC did not check
    std::deque<std::pair<hal_can_frame_t, hal_can_frame_t>> hbs_;  // heartbeats with their MAC frames
};

}  // namespace

ExternalController preflight_external(Link &link, const std::string &bus, const BusKey &key, Params &p,
                                      uint32_t start, const std::function<void(const std::string &)> &say,
                                      const std::function<void()> &adopted)
{
    ExternalController ec;
    Preflight pf(link, bus, key, (int)std::lround(p.get("ctl.host_node")), start);
    if (!pf.wait(kFindMs, [&](const hal_can_frame_t &) { return pf.heard(); })) {
        throw ExternalRefused{strf("no controller on bus '%s': no heartbeat (HB_CTRL 0x%03X) within %d ms (is it "
                                   "running, on this bus, at 1 Mbit/s?)", bus.c_str(), TANDEM_PROTO_HB_CTRL_FRAME_ID,
                                   kFindMs)};
    }
    const std::vector<uint8_t> id = pf.read_did(0xF181);
    if (id.size() != 4 || id[0] != 'C' || id[1] != 'T' || id[2] != 'L' || (id[3] != 'F' && id[3] != 'X')) {
        throw ExternalRefused{id.size() == 2 && id[0] == 0x7F
                                  ? strf("the node on bus '%s' is not a controller application (22 F181: NRC 0x%02X): "
                                         "a bootloader waiting for an image?", bus.c_str(), id[1])
                                  : "the node on bus '" + bus + "' answers 22 F181 with something other than CTL"};
    }
    ec.build = std::string(id.begin(), id.end());
    ec.numeric = id[3] == 'X' ? "fixed" : "float";
    const std::vector<uint8_t> h = pf.read_did(0xF1A1);
    if (h.size() != 4) {
        throw ExternalRefused{"the controller does not say the parameter schema it was built with (22 F1A1" +
                              (h.size() == 2 ? strf(": NRC 0x%02X", h[1]) : std::string()) +
                              "): a build older than this HIL; flash it from this tree"};
    }
    ec.schema_hash = (uint32_t)h[0] << 24 | (uint32_t)h[1] << 16 | (uint32_t)h[2] << 8 | h[3];
    if (ec.schema_hash != TANDEM_PARAM_SCHEMA_HASH) {
        throw ExternalRefused{"the controller was built from another parameter schema: its hash " +
                              hex32(ec.schema_hash) + ", this HIL's params.csv " + hex32(TANDEM_PARAM_SCHEMA_HASH) +
                              " (indices would mean other parameters); nothing written"};
    }
    say(strf("controller found on %s: %s (%s build), parameter schema %s", bus.c_str(), ec.build.c_str(),
             ec.numeric.c_str(), hex32(ec.schema_hash).c_str()));
    // the first read learns the session and the freshness; then the mode, from a heartbeat that checks
    std::vector<Reply> old(CTL_PARAM_COUNT);
    old[0] = pf.request(TANDEM_PROTO_HOST_CMD_OPCODE_PARAM_READ_CHOICE, 0, 0, 0);
    if (!pf.heartbeat(pf.session(), &ec.mode, &ec.fault, &ec.hb_fresh) &&
        !pf.wait(kFindMs, [&](const hal_can_frame_t &f) {
            return f.id == TANDEM_PROTO_HB_CTRL_MAC_FRAME_ID && pf.heartbeat(pf.session(), &ec.mode, &ec.fault,
                                                                              &ec.hb_fresh);
        })) {
        throw ExternalRefused{"the controller's heartbeats do not check under the run's key and its session: not "
                              "the controller that answers the commands?"};
    }
    if (ec.mode != TANDEM_PROTO_HB_CTRL_STATE_IDLE_CHOICE || ec.fault != TANDEM_PROTO_HB_CTRL_FAULT_NONE_CHOICE) {
        throw ExternalRefused{std::string("the controller is in ") +
                              name_or(tandem_proto_hb_ctrl_state_name((uint8_t)ec.mode), "an unknown mode") +
                              (ec.fault ? std::string(" (") + name_or(tandem_proto_hb_ctrl_fault_name((uint8_t)ec.fault),
                                                                      "?") + ")" : std::string()) +
                              ", not IDLE: a run starts from IDLE (./tandem ctl --bus URL release, then idle); "
                              "nothing written"};
    }
    // what it holds now, every value: a refusal restores them
    for (int i = 1; i < CTL_PARAM_COUNT; ++i) {
        old[i] = pf.request(TANDEM_PROTO_HOST_CMD_OPCODE_PARAM_READ_CHOICE, i, 0, 0);
        if (old[i].status != TANDEM_PROTO_HOST_REPLY_STATUS_OK_CHOICE) {
            throw ExternalRefused{strf("the controller did not read out its parameter %d: %s; nothing written", i,
                                       name_or(tandem_proto_host_reply_status_name((uint8_t)old[i].status), "?"))};
        }
    }
    if (adopted) {
        // a rig's run: the controller's own values, but for those the run sets (its scenario, --set)
        for (const auto &pi : tandem_params_all) {
            if (pi.fw_index >= 0 && !p.was_set(pi.name)) {
                char text[64];
                if (!decimal_format(old[pi.fw_index].mantissa, old[pi.fw_index].exp10, text, sizeof text)) {
                    throw ExternalRefused{std::string("the controller's ") + pi.name + " reads as no decimal number"};
                }
                p.set(pi.name, text);
                ++ec.adopted;
            }
        }
        adopted();
    }
    std::vector<int> written;
    // the values written so far back as they were: what could not be, named
    auto restore = [&]() {
        std::string lost;
        for (auto it = written.rbegin(); it != written.rend(); ++it) {
            bool ok = false;
            try {
                ok = pf.request(TANDEM_PROTO_HOST_CMD_OPCODE_PARAM_WRITE_CHOICE, *it, old[*it].mantissa,
                                old[*it].exp10).status == TANDEM_PROTO_HOST_REPLY_STATUS_OK_CHOICE;
            } catch (const std::exception &) {
                ok = false;
            } catch (const ExternalRefused &) {
                ok = false;
            }
            if (!ok) {
                lost += (lost.empty() ? "" : ", ") + fw_name(*it);
            }
        }
        return written.empty() ? std::string("nothing was written")
                               : lost.empty() ? strf("the %zu value(s) written were restored", written.size())
                                              : strf("%zu value(s) written, not restored: ", written.size()) + lost;
    };
    for (const auto &pi : tandem_params_all) {
        if (pi.fw_index < 0 || std::string(pi.name) == "ctl.host_node") {
            continue;  // (who may command is the controller's own, set at its start)
        }
        int32_t m = 0;
        int8_t e = 0;
        if (!decimal_parse(p.text(pi.name).c_str(), &m, &e)) {
            throw std::runtime_error("not a decimal value: " + std::string(pi.name) + " " + p.text(pi.name));
        }
        if (normal(m, e) == normal(old[pi.fw_index].mantissa, old[pi.fw_index].exp10)) {
            ++ec.unchanged;
            continue;
        }
        Reply w, r;
        try {
            w = pf.request(TANDEM_PROTO_HOST_CMD_OPCODE_PARAM_WRITE_CHOICE, pi.fw_index, m, e);
            if (w.status == TANDEM_PROTO_HOST_REPLY_STATUS_OK_CHOICE) {
                written.push_back(pi.fw_index);
                r = pf.request(TANDEM_PROTO_HOST_CMD_OPCODE_PARAM_READ_CHOICE, pi.fw_index, 0, 0);
            }
        } catch (const std::runtime_error &err) {  // it stopped answering: what was written goes back if it can
            throw std::runtime_error(std::string(err.what()) + " while writing " + pi.name + "; " + restore());
        }
        if (w.status != TANDEM_PROTO_HOST_REPLY_STATUS_OK_CHOICE) {
            throw ExternalRefused{std::string("the controller refused ") + pi.name + " = " + p.text(pi.name) + ": " +
                                  name_or(tandem_proto_host_reply_status_name((uint8_t)w.status), "?") + "; " +
                                  restore()};
        }
        if (r.status != TANDEM_PROTO_HOST_REPLY_STATUS_OK_CHOICE || normal(r.mantissa, r.exp10) != normal(m, e)) {
            throw ExternalRefused{std::string("the controller read back ") + pi.name + " as " +
                                  dec(r.mantissa * std::pow(10.0, r.exp10)) + " after " + p.text(pi.name) +
                                  " was written; " + restore()};
        }
        ++ec.written;
    }
    ec.session = pf.session();
    ec.fresh = pf.fresh();
    say(strf("%d parameter(s) written and read back, %d already as the run's", ec.written, ec.unchanged));
    return ec;
}

}  // namespace tandem
