#include "telemetry.hpp"

#include <cstring>

#include "tandem/can_frame_t.hpp"
#include "tandem/ctl_state_t.hpp"
#include "tandem/event_t.hpp"
#include "tandem/params_t.hpp"
#include "tandem/truth_t.hpp"

namespace tandem {

void RunLog::params(const Params &p)
{
    tandem::params_t pm;
    pm.utime = 0;
    for (const auto &n : p.names()) {
        pm.names.push_back(n);
        pm.values.push_back(p.get(n));
    }
    pm.n = (int32_t)pm.names.size();
    log_.write("TANDEM_PARAMS", 0, pm);
}

void RunLog::event(int64_t utime, const std::string &kind, const std::string &text)
{
    tandem::event_t e;
    e.utime = utime;
    e.kind = kind;
    e.text = text;
    log_.write("TANDEM_EVENT", utime, e);
}

void RunLog::frame(int64_t utime, const hal_can_frame_t &f, int dir)
{
    tandem::can_frame_t cf;
    cf.utime = utime;
    cf.id = (int32_t)f.id;
    cf.dlc = (int8_t)f.dlc;
    std::memset(cf.data, 0, 8);
    std::memcpy(cf.data, f.data, f.dlc);
    cf.dir = (int8_t)dir;
    log_.write("TANDEM_CAN", utime, cf);
}

void RunLog::truth(int64_t utime, int cycle, const Truth &t, bool drive1_enabled, bool drive2_enabled)
{
    tandem::truth_t tt;
    tt.utime = utime;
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
    tt.drive1_enabled = drive1_enabled;
    tt.drive2_enabled = drive2_enabled;
    log_.write("TANDEM_TRUTH", utime, tt);
}

void RunLog::trace(int64_t utime, const fw_trace_t &tr)
{
    tandem::ctl_state_t c;
    c.utime = utime;
    c.cycle = (int32_t)tr.cycle;
    c.mode = (int8_t)tr.mode;
    c.fault = (int8_t)tr.fault;
    c.saturated = (int8_t)tr.flags;
    c.unknown_ids = (int32_t)tr.unknown_ids;
    c.bad_dlcs = (int32_t)tr.bad_dlcs;
#define COPY(n) c.n = tr.n * 1e-9;  // the trace carries nano-units
    FW_TRACE_FIELDS(COPY)
#undef COPY
    log_.write("TANDEM_CTL", utime, c);
}

}  // namespace tandem
