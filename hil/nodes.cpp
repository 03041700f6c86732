#include "nodes.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "timing.hpp"

extern "C" {
#include "tandem_proto_meta.h"
}

namespace tandem {

double Noise::normal()
{
    if (have_) {
        have_ = false;
        return spare_;
    }
    const double u1 = ((g_() >> 11) + 0.5) * (1.0 / 9007199254740992.0);
    const double u2 = ((g_() >> 11) + 0.5) * (1.0 / 9007199254740992.0);
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(2 * M_PI * u2);
    have_ = true;
    return r * std::cos(2 * M_PI * u2);
}

hal_can_frame_t make_frame(uint32_t id, const uint8_t *buf, int n)
{
    hal_can_frame_t f{};
    f.id = id;
    f.dlc = (uint8_t)n;
    std::memcpy(f.data, buf, n);
    return f;
}

namespace {
// a physical value as the signal's raw integer (round to nearest), clamped to [lo, hi]
long raw(double v, double scale, long lo, long hi) { return std::clamp(std::lround(v / scale), lo, hi); }
}  // namespace

// the raw integer of signal S (TANDEM_PROTO_<MSG>_<SIG>) for physical value v, by the DBC's scaling
#define TO_RAW(v, S) raw((v), S##_SCALE, S##_RAW_MIN, S##_RAW_MAX)

PlantNodes::PlantNodes(const Params &p, Plant &plant)
    : plant_(plant), noise_((uint64_t)p.get("plant.seed")), period_(kPeriod), scale_(p.get("plant.noise")),
      m_per_count_(p.get("plant.lead") / p.get("plant.enc_cpr")), defl_res_(p.get("plant.defl_res")),
      defl_noise_(p.get("plant.defl_noise")), pos_res_(p.get("plant.pos_res")), pos_noise_(p.get("plant.pos_noise")),
      limit_(p.get("plant.current_limit")), timeout_((int)p.get("plant.cmd_timeout"))
{
}

std::vector<hal_can_frame_t> PlantNodes::sample(int cycle)
{
    std::vector<hal_can_frame_t> out;
    const Truth t = plant_.truth();
    uint8_t buf[8];
    for (int i = 0; i < 2; ++i) {
        const long counts = std::lround(t.x[i] / m_per_count_);
        struct tandem_proto_drive1_fb_t d {};
        d.enc_counts = (int32_t)(((counts & 0xFFFFFF) ^ 0x800000) - 0x800000);  // the 24-bit counter wraps
        const double vel = cycle > 0 ? (counts - last_counts_[i]) * m_per_count_ / period_ : 0.0;
        last_counts_[i] = counts;
        d.velocity = (int16_t)TO_RAW(vel, TANDEM_PROTO_DRIVE1_FB_VELOCITY);
        d.current = (int16_t)TO_RAW(t.current[i], TANDEM_PROTO_DRIVE1_FB_CURRENT);
        d.enabled = enabled_[i];
        d.timeout = timed_out_[i];
        d.limited = limited_[i];
        d.alive = alive_[i];
        alive_[i] = (alive_[i] + 1) & 0xF;
        const int n = tandem_proto_drive1_fb_pack(buf, &d, sizeof buf);
        out.push_back(make_frame(i == 0 ? TANDEM_PROTO_DRIVE1_FB_FRAME_ID : TANDEM_PROTO_DRIVE2_FB_FRAME_ID, buf, n));
    }
    struct tandem_proto_sensors_t s {};
    auto quant = [](double v, double res) { return std::round(v / res) * res; };
    const double d1 = quant(t.defl[0] + scale_ * defl_noise_ * noise_.normal(), defl_res_);
    const double d2 = quant(t.defl[1] + scale_ * defl_noise_ * noise_.normal(), defl_res_);
    const double xm = quant(t.x_m + scale_ * pos_noise_ * noise_.normal(), pos_res_);
    sensed_[0] = d1;
    sensed_[1] = d2;
    sensed_[2] = xm;
    s.defl1 = (int16_t)TO_RAW(d1, TANDEM_PROTO_SENSORS_DEFL1);
    s.defl2 = (int16_t)TO_RAW(d2, TANDEM_PROTO_SENSORS_DEFL2);
    s.payload_pos = (int32_t)TO_RAW(xm, TANDEM_PROTO_SENSORS_PAYLOAD_POS);
    s.payload_present = t.present;
    s.defl_ok = 1;
    s.pos_ok = 1;
    s.alive = sens_alive_;
    sens_alive_ = (sens_alive_ + 1) & 0xF;
    int n = tandem_proto_sensors_pack(buf, &s, sizeof buf);
    out.push_back(make_frame(TANDEM_PROTO_SENSORS_FRAME_ID, buf, n));
    // heartbeats at the DBC's rate, half a period after the controller's
    const int every = TANDEM_PROTO_HB_DRIVE1_CYCLE_TIME_MS / TANDEM_PROTO_SYNC_CYCLE_TIME_MS;
    if (cycle % every == every / 2) {
        for (int i = 0; i < 2; ++i) {
            struct tandem_proto_hb_drive1_t hb {};
            hb.state = enabled_[i] ? TANDEM_PROTO_HB_DRIVE1_STATE_ENABLED_CHOICE : TANDEM_PROTO_HB_DRIVE1_STATE_DISABLED_CHOICE;
            hb.fault = timed_out_[i] ? TANDEM_PROTO_HB_DRIVE1_FAULT_COMMAND_TIMEOUT_CHOICE : TANDEM_PROTO_HB_DRIVE1_FAULT_NONE_CHOICE;
            n = tandem_proto_hb_drive1_pack(buf, &hb, sizeof buf);
            out.push_back(make_frame(i == 0 ? TANDEM_PROTO_HB_DRIVE1_FRAME_ID : TANDEM_PROTO_HB_DRIVE2_FRAME_ID, buf, n));
        }
        struct tandem_proto_hb_sensors_t hs {TANDEM_PROTO_HB_SENSORS_STATE_OPERATIONAL_CHOICE, TANDEM_PROTO_HB_SENSORS_FAULT_NONE_CHOICE};
        n = tandem_proto_hb_sensors_pack(buf, &hs, sizeof buf);
        out.push_back(make_frame(TANDEM_PROTO_HB_SENSORS_FRAME_ID, buf, n));
    }
    return out;
}

void PlantNodes::command(const struct tandem_proto_drive_cmd_t &c)
{
    pending_ = c;
    have_pending_ = true;
}

int PlantNodes::boundary()
{
    int newly = 0;
    if (have_pending_) {
        silent_ = 0;
        const double amps[2] = {pending_.current1 * TANDEM_PROTO_DRIVE_CMD_CURRENT1_SCALE,
                                pending_.current2 * TANDEM_PROTO_DRIVE_CMD_CURRENT2_SCALE};
        const bool en[2] = {pending_.enable1 != 0, pending_.enable2 != 0};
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

}  // namespace tandem
