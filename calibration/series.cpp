#include "series.hpp"

#include <cmath>
#include <string>

extern "C" {
#include "tandem_proto.h"
#include "tandem_proto_meta.h"
}

namespace tandem::calib {

namespace {

// the alive counter of a frame that carries one (the low 4 bits of the SYNC counter of the cycle it belongs
// to), or -1
int alive_of(const Frame &f)
{
    if ((f.id == TANDEM_PROTO_DRIVE1_FB_FRAME_ID || f.id == TANDEM_PROTO_DRIVE2_FB_FRAME_ID) &&
        f.dlc == TANDEM_PROTO_DRIVE1_FB_LENGTH) {
        tandem_proto_drive1_fb_t d;
        return tandem_proto_drive1_fb_unpack(&d, f.data, f.dlc) == 0 ? d.alive : -1;
    }
    if (f.id == TANDEM_PROTO_SENSORS_FRAME_ID && f.dlc == TANDEM_PROTO_SENSORS_LENGTH) {
        tandem_proto_sensors_t s;
        return tandem_proto_sensors_unpack(&s, f.data, f.dlc) == 0 ? s.alive : -1;
    }
    if (f.id == TANDEM_PROTO_DRIVE_CMD_FRAME_ID && f.dlc == TANDEM_PROTO_DRIVE_CMD_LENGTH) {
        tandem_proto_drive_cmd_t d;
        return tandem_proto_drive_cmd_unpack(&d, f.data, f.dlc) == 0 ? d.alive : -1;
    }
    return -1;
}

}  // namespace

std::vector<Cycle> cycles_of(const Recording &r, Continuity *cont_out)
{
    Continuity cont;
    std::vector<Cycle> out;
    long last[2] = {0, 0};
    bool seen[2] = {false, false};
    double unwrapped[2] = {0, 0};
    int mode = -1;
    bool held = false, commanded = false;
    bool any_fb[2] = {false, false}, any_sensors = false, any_cmd = false;
    // a new cycle with SYNC counter `counter` (lost: rebuilt without its SYNC)
    auto open_cycle = [&](int counter, bool lost) {
        out.emplace_back();
        out.back().mode = mode;
        out.back().commanded = commanded;
        out.back().counter = counter;
        out.back().sync_lost = lost;
    };
    for (const Frame &f : r.frames) {
        if (f.id == TANDEM_PROTO_SYNC_FRAME_ID) {
            tandem_proto_sync_t sy;
            const int counter = tandem_proto_sync_unpack(&sy, f.data, f.dlc) == 0 ? sy.counter : -1;
            if (counter >= 0 && !out.empty() && out.back().counter >= 0) {
                // the cycles between the last one and this SYNC were lost whole (their SYNC and every frame)
                const int skipped = (counter - out.back().counter - 1 + 256) % 256;
                if (skipped > 0 && skipped < 128) {
                    ++cont.gaps;
                    for (int k = 1; k <= skipped; ++k) {
                        open_cycle((out.back().counter + 1) % 256, true);
                        ++cont.syncs_lost;
                        ++cont.cycles_lost;
                    }
                }
            }
            open_cycle(counter, false);
            continue;
        }
        if (f.id == TANDEM_PROTO_HOST_CMD_FRAME_ID) {
            tandem_proto_host_cmd_t hc;
            if (held && tandem_proto_host_cmd_unpack(&hc, f.data, f.dlc) == 0 &&
                hc.opcode != TANDEM_PROTO_HOST_CMD_OPCODE_MODE_CHOICE) {
                commanded = true;
            }
            continue;
        }
        if (f.id == TANDEM_PROTO_HB_CTRL_FRAME_ID) {
            tandem_proto_hb_ctrl_t hb;
            if (tandem_proto_hb_ctrl_unpack(&hb, f.data, f.dlc) == 0) {
                mode = hb.state;
                held = held || mode == TANDEM_PROTO_HB_CTRL_STATE_HOLD_CHOICE;
                if (!out.empty()) {
                    out.back().mode = mode;
                }
            }
            continue;
        }
        if (out.empty()) {
            continue;  // before the first SYNC
        }
        // a frame names its cycle by its alive counter: the next cycle's, its SYNC lost, opens that cycle
        const int alive = alive_of(f);
        if (alive >= 0 && out.back().counter >= 0 && alive != (out.back().counter & 0xF)) {
            if (alive == ((out.back().counter + 1) & 0xF)) {
                open_cycle((out.back().counter + 1) % 256, true);
                ++cont.syncs_lost;
                ++cont.gaps;
            } else {
                ++cont.out_of_place;  // a late command, or one of a cycle long gone: no cycle's
                continue;
            }
        }
        Cycle &c = out.back();
        if (f.id == TANDEM_PROTO_DRIVE1_FB_FRAME_ID || f.id == TANDEM_PROTO_DRIVE2_FB_FRAME_ID) {
            const int i = f.id == TANDEM_PROTO_DRIVE1_FB_FRAME_ID ? 0 : 1;
            tandem_proto_drive1_fb_t d;  // both drives' feedback share one layout
            if (f.dlc != TANDEM_PROTO_DRIVE1_FB_LENGTH || tandem_proto_drive1_fb_unpack(&d, f.data, f.dlc) != 0) {
                continue;
            }
            const long raw = d.enc_counts;
            if (seen[i]) {
                long step = raw - last[i];
                step = ((step + 0x800000) & 0xFFFFFF) - 0x800000;  // the 24-bit counter wraps
                unwrapped[i] += (double)step;
            } else {
                unwrapped[i] = (double)raw;
                seen[i] = true;
            }
            last[i] = raw;
            c.fb[i] = any_fb[i] = true;
            c.counts[i] = unwrapped[i];
            c.enabled[i] = d.enabled;
            c.limited[i] = d.limited || d.timeout || d.fault;
        } else if (f.id == TANDEM_PROTO_SENSORS_FRAME_ID) {
            tandem_proto_sensors_t s;
            if (f.dlc != TANDEM_PROTO_SENSORS_LENGTH || tandem_proto_sensors_unpack(&s, f.data, f.dlc) != 0) {
                continue;
            }
            c.sensors = any_sensors = true;
            c.defl[0] = s.defl1 * TANDEM_PROTO_SENSORS_DEFL1_SCALE;
            c.defl[1] = s.defl2 * TANDEM_PROTO_SENSORS_DEFL2_SCALE;
            c.xm = s.payload_pos * TANDEM_PROTO_SENSORS_PAYLOAD_POS_SCALE;
            c.present = s.payload_present;
            c.defl_ok = s.defl_ok;
        } else if (f.id == TANDEM_PROTO_DRIVE_CMD_FRAME_ID) {
            tandem_proto_drive_cmd_t d;
            if (f.dlc != TANDEM_PROTO_DRIVE_CMD_LENGTH || tandem_proto_drive_cmd_unpack(&d, f.data, f.dlc) != 0) {
                continue;
            }
            c.cmd = any_cmd = true;
            c.i_cmd[0] = d.current1 * TANDEM_PROTO_DRIVE_CMD_CURRENT1_SCALE;
            c.i_cmd[1] = d.current2 * TANDEM_PROTO_DRIVE_CMD_CURRENT2_SCALE;
            c.cmd_on[0] = d.enable1;
            c.cmd_on[1] = d.enable2;
        }
    }
    std::string missing;
    if (out.empty()) {
        missing += " SYNC";
    }
    if (!any_fb[0]) {
        missing += " DRIVE1_FB";
    }
    if (!any_fb[1]) {
        missing += " DRIVE2_FB";
    }
    if (!any_sensors) {
        missing += " SENSORS";
    }
    if (!any_cmd) {
        missing += " DRIVE_CMD";
    }
    if (!missing.empty()) {
        throw InputError("the recording lacks frames the fit needs:" + missing + " (a capture of the whole bus is needed)");
    }
    // a cycle lost whole holds nothing: fill its positions, deflections and commands in a straight line between
    // its neighbours, so that the low-pass runs on through it (the samples that lean on it are not used)
    for (size_t k = 1; k + 1 < out.size(); ++k) {
        if (!(out[k].sync_lost && !out[k].fb[0] && !out[k].fb[1] && !out[k].sensors)) {
            continue;
        }
        size_t b = k + 1;
        while (b < out.size() && out[b].sync_lost && !out[b].fb[0] && !out[b].fb[1] && !out[b].sensors) {
            ++b;
        }
        if (b >= out.size()) {
            break;
        }
        const Cycle &lo = out[k - 1], &hi = out[b];
        for (size_t j = k; j < b; ++j) {
            const double w = double(j - (k - 1)) / double(b - (k - 1));
            for (int i = 0; i < 2; ++i) {
                out[j].counts[i] = lo.counts[i] + w * (hi.counts[i] - lo.counts[i]);
                out[j].defl[i] = lo.defl[i] + w * (hi.defl[i] - lo.defl[i]);
                out[j].i_cmd[i] = lo.i_cmd[i] + w * (hi.i_cmd[i] - lo.i_cmd[i]);
                out[j].cmd_on[i] = lo.cmd_on[i] && hi.cmd_on[i];
            }
            out[j].xm = lo.xm + w * (hi.xm - lo.xm);
        }
        k = b;
    }
    if (cont_out) {
        *cont_out = cont;
    }
    return out;
}

std::vector<double> lowpass(const std::vector<double> &x, double cutoff_hz, double period)
{
    // bilinear second-order Butterworth
    const double w = std::tan(M_PI * cutoff_hz * period), w2 = w * w, q = std::sqrt(2.0);
    const double n = 1 + q * w + w2;
    const double b0 = w2 / n, b1 = 2 * b0, b2 = b0, a1 = 2 * (w2 - 1) / n, a2 = (1 - q * w + w2) / n;
    auto pass = [&](std::vector<double> y) {
        if (y.empty()) {
            return y;
        }
        double x1 = y[0], x2 = y[0], y1 = y[0], y2 = y[0];  // start at rest on the first value
        for (double &v : y) {
            const double x0 = v, y0 = b0 * x0 + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
            x2 = x1;
            x1 = x0;
            y2 = y1;
            y1 = y0;
            v = y0;
        }
        return y;
    };
    std::vector<double> y = pass(x);
    std::vector<double> r(y.rbegin(), y.rend());
    r = pass(r);
    return std::vector<double>(r.rbegin(), r.rend());
}

Signals signals_of(const std::vector<Cycle> &c, const SignalOptions &o)
{
    const size_t n = c.size();
    Signals s;
    const double h = s.period;
    std::vector<double> x[2], d[2], u[2], f[2], y(n, 0.0);
    for (int i = 0; i < 2; ++i) {
        f[i].resize(n);
        x[i].resize(n);
        d[i].resize(n);
        u[i].resize(n);
        for (size_t k = 0; k < n; ++k) {
            x[i][k] = c[k].counts[i] * o.m_per_count;
            d[i][k] = c[k].defl[i];
            // the force over the interval around sample k (the second
            // difference at k spans [t_k-1, t_k+1]): half of each command
            // held there. The drives take a command at the boundary after the
            // cycle that answered (a zero-order hold, one period late), so
            // [t_k-1, t_k] ran on cycle k-2's and [t_k, t_k+1] on cycle k-1's.
            const double prev = k > 1 && c[k - 2].cmd_on[i] ? c[k - 2].i_cmd[i] : 0.0;
            const double now = k > 0 && c[k - 1].cmd_on[i] ? c[k - 1].i_cmd[i] : 0.0;
            u[i][k] = o.force_per_amp * 0.5 * (prev + now);
            f[i][k] = o.force_per_amp * now;
        }
    }
    for (size_t k = 0; k < n; ++k) {
        y[k] = 0.5 * ((x[0][k] - d[0][k]) + (x[1][k] - d[1][k]));  // the payload, through both arms
    }
    std::vector<double> xf[2], df[2], uf[2], yf = lowpass(y, o.cutoff_hz, h);
    for (int i = 0; i < 2; ++i) {
        xf[i] = lowpass(x[i], o.cutoff_hz, h);
        df[i] = lowpass(d[i], o.cutoff_hz, h);
        uf[i] = lowpass(u[i], o.cutoff_hz, h);
    }
    // where a sample may be used: whole cycles around it, holding, pads in
    // contact, drives on and not limited; away from the edges by the filter's
    // settling time
    std::vector<char> ok(n, 0);
    for (size_t k = 1; k + 1 < n; ++k) {
        bool g = true;
        for (size_t j = k - 1; j <= k + 1; ++j) {
            const Cycle &q = c[j];
            g = g && q.fb[0] && q.fb[1] && q.sensors && q.cmd && q.present && q.defl_ok && q.commanded;
            g = g && (q.mode == TANDEM_PROTO_HB_CTRL_STATE_HOLD_CHOICE || q.mode == TANDEM_PROTO_HB_CTRL_STATE_MOVE_CHOICE);
            g = g && q.enabled[0] && q.enabled[1] && !q.limited[0] && !q.limited[1];
            g = g && q.defl[0] > o.contact_defl && q.defl[1] < -o.contact_defl;
        }
        ok[k] = g;
    }
    const long guard = (long)std::lround(3.0 / (o.cutoff_hz * h));
    std::vector<char> use(n, 0);
    {
        long run_start = -1;
        for (long k = 0; k <= (long)n; ++k) {
            const bool g = k < (long)n && ok[(size_t)k];
            if (g && run_start < 0) {
                run_start = k;
            } else if (!g && run_start >= 0) {
                for (long j = run_start + guard; j < k - guard; ++j) {
                    use[(size_t)j] = 1;
                }
                run_start = -1;
            }
        }
    }
    auto dif = [&](const std::vector<double> &z, size_t k) { return (z[k + 1] - z[k - 1]) / (2 * h); };
    auto dif2 = [&](const std::vector<double> &z, size_t k) { return (z[k + 1] - 2 * z[k] + z[k - 1]) / (h * h); };
    for (int i = 0; i < 2; ++i) {
        s.a[i].assign(n, 0.0);
        s.v[i].assign(n, 0.0);
        s.d[i] = df[i];
        s.dd[i].assign(n, 0.0);
        s.u[i] = uf[i];
        s.s[i].assign(n, 0.0);
        s.axis_ok[i].assign(n, 0);
        for (size_t k = 1; k + 1 < n; ++k) {
            s.a[i][k] = dif2(xf[i], k);
            s.v[i][k] = dif(xf[i], k);
            s.dd[i][k] = dif(df[i], k);
        }
        // Coulomb friction is f_c sign(v) where the axis moves and has moved
        // the same way for the filter's settling time either side
        for (size_t k = 0; k < n; ++k) {
            if (!use[k] || std::fabs(s.v[i][k]) < o.v_min) {
                continue;
            }
            const double sg = s.v[i][k] > 0 ? 1.0 : -1.0;
            bool steady = k >= (size_t)guard && k + (size_t)guard < n;
            for (long j = -guard; steady && j <= guard; ++j) {
                steady = s.v[i][k + j] * sg > 0.5 * o.v_min;
            }
            if (steady) {
                s.s[i][k] = sg;
                s.axis_ok[i][k] = 1;
            }
        }
    }
    s.am.assign(n, 0.0);
    s.payload_ok = use;
    s.y = yf;
    s.vy.assign(n, 0.0);
    for (int i = 0; i < 2; ++i) {
        s.x_raw[i] = x[i];
        s.d_raw[i] = d[i];
        s.f_raw[i] = f[i];
    }
    s.t.resize(n);
    for (size_t k = 1; k + 1 < n; ++k) {
        s.am[k] = dif2(yf, k);
        s.vy[k] = dif(yf, k);
    }
    for (size_t k = 0; k < n; ++k) {
        s.t[k] = k * h;
    }
    return s;
}

}  // namespace tandem::calib
