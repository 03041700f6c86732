#include "fw_app.h"
#include "fw_app_priv.h"

#include <stddef.h>

#include "tandem_e2e.h"
#include "tandem_proto.h"
#include "tandem_proto_meta.h"

#define HAVE_ALL 0x7u
/* the cyclic rates are the DBC's (GenMsgCycleTime), in control periods */
#define PERIOD_MS TANDEM_PROTO_SYNC_CYCLE_TIME_MS
#define NODE_CTRL_HB_EVERY (TANDEM_PROTO_HB_CTRL_CYCLE_TIME_MS / PERIOD_MS)
#define TELEMETRY_EVERY (TANDEM_PROTO_TELEMETRY_CYCLE_TIME_MS / PERIOD_MS)
/* the periodic heartbeat half a telemetry period off the telemetry (the two, and the heartbeat's MAC, never
 * load one cycle together), in the middle of its own period (55 ms after start: the first reports a mode the
 * start has settled, as the one at 100 ms did) */
#define NODE_CTRL_HB_PHASE ((NODE_CTRL_HB_EVERY + TELEMETRY_EVERY) / 2u)
_Static_assert(NODE_CTRL_HB_EVERY % TELEMETRY_EVERY == 0 && NODE_CTRL_HB_PHASE % TELEMETRY_EVERY != 0,
               "the heartbeat's phase falls between telemetry frames");

/* the core's modes and faults are the DBC's states and fault codes */
_Static_assert(CTL_MODE_IDLE == TANDEM_PROTO_HB_CTRL_STATE_IDLE_CHOICE, "DBC state table");
_Static_assert(CTL_MODE_APPROACH == TANDEM_PROTO_HB_CTRL_STATE_APPROACH_CHOICE, "DBC state table");
_Static_assert(CTL_MODE_GRASP == TANDEM_PROTO_HB_CTRL_STATE_GRASP_CHOICE, "DBC state table");
_Static_assert(CTL_MODE_HOLD == TANDEM_PROTO_HB_CTRL_STATE_HOLD_CHOICE, "DBC state table");
_Static_assert(CTL_MODE_MOVE == TANDEM_PROTO_HB_CTRL_STATE_MOVE_CHOICE, "DBC state table");
_Static_assert(CTL_MODE_INSERT == TANDEM_PROTO_HB_CTRL_STATE_INSERT_CHOICE, "DBC state table");
_Static_assert(CTL_MODE_RELEASE == TANDEM_PROTO_HB_CTRL_STATE_RELEASE_CHOICE, "DBC state table");
_Static_assert(CTL_MODE_FAULT == TANDEM_PROTO_HB_CTRL_STATE_FAULT_CHOICE, "DBC state table");
_Static_assert(CTL_MODE_SAFE_HOLD == TANDEM_PROTO_HB_CTRL_STATE_SAFE_HOLD_CHOICE, "DBC state table");
_Static_assert(CTL_FAULT_NONE == TANDEM_PROTO_HB_CTRL_FAULT_NONE_CHOICE, "DBC fault table");
_Static_assert(CTL_FAULT_PAYLOAD_LOST == TANDEM_PROTO_HB_CTRL_FAULT_PAYLOAD_LOST_CHOICE, "DBC fault table");
_Static_assert(CTL_FAULT_DEFLECTION == TANDEM_PROTO_HB_CTRL_FAULT_DEFLECTION_LIMIT_CHOICE, "DBC fault table");
_Static_assert(CTL_FAULT_INPUT_TIMEOUT == TANDEM_PROTO_HB_CTRL_FAULT_INPUT_TIMEOUT_CHOICE, "DBC fault table");
_Static_assert(CTL_FAULT_DRIVE == TANDEM_PROTO_HB_CTRL_FAULT_DRIVE_CHOICE, "DBC fault table");
_Static_assert(CTL_FAULT_NUMERIC == TANDEM_PROTO_HB_CTRL_FAULT_NUMERIC_CHOICE, "DBC fault table");
/* DRIVE2_FB is decoded with DRIVE1_FB's unpack: the DBC gives both one layout (tests/py/test_proto.py holds
 * every signal's place and scaling equal; here the lengths and the struct) */
_Static_assert(TANDEM_PROTO_DRIVE1_FB_LENGTH == TANDEM_PROTO_DRIVE2_FB_LENGTH, "DRIVE1_FB and DRIVE2_FB: one layout");
_Static_assert(sizeof(struct tandem_proto_drive1_fb_t) == sizeof(struct tandem_proto_drive2_fb_t),
               "DRIVE1_FB and DRIVE2_FB: one layout");

/* a wire integer clamped to a signed 16-bit signal */
static int16_t sat16(int32_t v) { return (int16_t)(v > INT16_MAX ? INT16_MAX : (v < INT16_MIN ? INT16_MIN : v)); }

void fw_app_send(fw_app_t *app, uint32_t id, const uint8_t *data, int len)
{
    hal_can_frame_t f = {.id = id, .dlc = (uint8_t)len};
    for (int i = 0; i < len && i < 8; ++i) {
        f.data[i] = data[i];
    }
    app->hooks.send(app->hooks.ctx, &f);
}

void fw_app_send_mac(fw_app_t *app, const uint8_t *data, int len, uint32_t id, uint32_t mac_id, uint32_t fresh)
{
    if (!app->keyed) {
        return;
    }
    struct tandem_proto_host_cmd_mac_t m = {
        .fresh = fresh, .mac = tandem_mac_frame(&app->key, (uint16_t)id, data, (uint8_t)len, app->hooks.session, fresh)};
    uint8_t buf[8];
    /* the three MAC frames share one layout (HOST_CMD_MAC's pack serves them all) */
    if (tandem_proto_host_cmd_mac_pack(buf, &m, sizeof buf) == 8) {
        fw_app_send(app, mac_id, buf, 8);
    }
}

void fw_app_send_authenticated(fw_app_t *app, uint32_t id, const uint8_t *data, int len, uint32_t mac_id,
                               uint32_t fresh)
{
    fw_app_send(app, id, data, len);
    fw_app_send_mac(app, data, len, id, mac_id, fresh);
}

void fw_app_reconfigure(fw_app_t *app)
{
    ctl_ctrl_configure(&app->params, num_ratio(PERIOD_MS, 1000), &app->cfg);
}

/* the last heartbeat's MAC frame, where it is due */
static void heartbeat_mac(fw_app_t *app)
{
    if (app->hb_mac_due) {
        app->hb_mac_due = false;
        fw_app_send_mac(app, app->hb_data, app->hb_len, TANDEM_PROTO_HB_CTRL_FRAME_ID, TANDEM_PROTO_HB_CTRL_MAC_FRAME_ID,
                        app->hb_fresh);
    }
}

/* the heartbeat: the controller's state and fault code, as last reported. Its MAC frame follows at once
 * (mac_now) or at the start of the next cycle's step, so that a mode change's cycle does not carry the MAC's
 * work too (the target's per-step budget: BENCHMARKS.md) */
static void heartbeat(fw_app_t *app, bool mac_now)
{
    struct tandem_proto_hb_ctrl_t hb = {.state = (uint8_t)app->st.mode, .fault = (uint8_t)app->st.fault};
    int n = tandem_proto_hb_ctrl_pack(app->hb_data, &hb, sizeof app->hb_data);
    if (n > 0) {
        fw_app_send(app, TANDEM_PROTO_HB_CTRL_FRAME_ID, app->hb_data, n);
        app->hb_len = (uint8_t)n;
        app->hb_fresh++;
        app->hb_mac_due = app->keyed;
    }
    app->hb_mode = app->st.mode;
    app->hb_fault = app->st.fault;
    if (mac_now) {
        heartbeat_mac(app);
    }
}

void fw_app_init(fw_app_t *app, const fw_hooks_t *hooks, const ctl_params_t *p)
{
    *app = (fw_app_t){0};
    app->hooks = *hooks;
    if (hooks->key) {
        tandem_mac_key_init(&app->key, hooks->key);
        app->keyed = true;
        app->hooks.key = NULL; /* the expanded key is kept, the port's copy is not referred to */
    }
    app->hooks.session &= 0x7FFFFFFFu; /* it travels as a reply's signed value */
    if (p) {
        app->params = *p;
    } else {
        ctl_params_defaults(&app->params);
    }
    fw_app_reconfigure(app);
    ctl_ctrl_init(&app->st);
    /* boot-up heartbeat (as CANopen's boot-up message): the node is on the bus (its MAC at once: no cycle
     * runs before the first SYNC) */
    heartbeat(app, true);
}

void fw_app_set_applied(fw_app_t *app, int32_t ma1, int32_t ma2)
{
    app->st.u_prev[0] = num_mul(num_from_decimal(ma1, TANDEM_PROTO_DRIVE_CMD_CURRENT1_EXP10), app->cfg.force_per_amp);
    app->st.u_prev[1] = num_mul(num_from_decimal(ma2, TANDEM_PROTO_DRIVE_CMD_CURRENT2_EXP10), app->cfg.force_per_amp);
}

static void emit_trace(fw_app_t *app, const ctl_outputs_t *out)
{
    if (!app->hooks.trace) {
        return;
    }
    const ctl_ctrl_tel_t *t = &app->st.tel;
    fw_trace_t tr = {0};
    tr.cycle = app->st.cycle;
    tr.mode = (uint8_t)app->st.mode;
    tr.fault = (uint8_t)app->st.fault;
    tr.sync = app->sync;
    tr.flags = (uint8_t)((out->saturated[0] ? 1u : 0u) | (out->saturated[1] ? 2u : 0u));
    tr.unknown_ids = app->unknown_ids;
    tr.bad_dlcs = app->bad_dlcs;
    tr.x_md = num_to_nano(t->target.x);
    tr.v_md = num_to_nano(t->target.v);
    tr.a_md = num_to_nano(t->target.a);
    tr.x_m = num_to_nano(t->xm);
    tr.v_m = num_to_nano(t->vm);
    tr.a_m = num_to_nano(t->am);
    tr.w_m = num_to_nano(t->wm);
    tr.x1 = num_to_nano(t->x[0]);
    tr.x2 = num_to_nano(t->x[1]);
    tr.v1 = num_to_nano(t->v[0]);
    tr.v2 = num_to_nano(t->v[1]);
    tr.x1d = num_to_nano(t->law.xd[0]);
    tr.x2d = num_to_nano(t->law.xd[1]);
    tr.v1d = num_to_nano(t->law.vd[0]);
    tr.v2d = num_to_nano(t->law.vd[1]);
    tr.e1 = num_to_nano(t->law.e[0]);
    tr.e2 = num_to_nano(t->law.e[1]);
    tr.de1 = num_to_nano(t->law.de[0]);
    tr.de2 = num_to_nano(t->law.de[1]);
    tr.f1d = num_to_nano(t->law.fd[0]);
    tr.f2d = num_to_nano(t->law.fd[1]);
    tr.fmd = num_to_nano(t->law.fmd);
    tr.f_in = num_to_nano(t->f_in.x);
    tr.u1 = num_to_nano(t->u_applied[0]);
    tr.u2 = num_to_nano(t->u_applied[1]);
    tr.e_m = num_to_nano(t->law.em);
    tr.de_m = num_to_nano(t->law.dem);
    app->hooks.trace(app->hooks.ctx, &tr);
}

static void run_step(fw_app_t *app)
{
    heartbeat_mac(app); /* the last cycle's heartbeat's */
    if (app->st.job.active) {
        fw_app_check_move(app);
    }
    for (int i = 0; i < 2; ++i) {
        app->in.fresh_drive[i] = (app->have & (1u << i)) != 0;
    }
    app->in.fresh_sensors = (app->have & 4u) != 0;
    ctl_outputs_t out;
    ctl_ctrl_step(&app->cfg, &app->st, &app->in, &out);
    app->stepped = true;
    app->steps++;
    uint8_t buf[8];
    int n;
    /* periodic, and at once on a change of state or fault: the host (and the
     * HIL) follow the controller's mode from the heartbeat */
    if (app->steps % NODE_CTRL_HB_EVERY == NODE_CTRL_HB_PHASE || app->st.mode != app->hb_mode || app->st.fault != app->hb_fault) {
        heartbeat(app, false);
    }
    if (app->steps % TELEMETRY_EVERY == 0) {
        const ctl_ctrl_tel_t *t = &app->st.tel;
        struct tandem_proto_telemetry_t tm = {
            .payload_err = sat16(num_to_decimal(t->law.em, TANDEM_PROTO_TELEMETRY_PAYLOAD_ERR_EXP10)),
            .f1 = sat16(num_to_decimal(t->law.fd[0], TANDEM_PROTO_TELEMETRY_F1_EXP10)),
            .f2 = sat16(num_to_decimal(t->law.fd[1], TANDEM_PROTO_TELEMETRY_F2_EXP10)),
            .mode = (uint8_t)app->st.mode,
            .fault = (uint8_t)app->st.fault,
            .alive = (uint8_t)((app->steps / TELEMETRY_EVERY) & 0xFu),
        };
        n = tandem_proto_telemetry_pack(buf, &tm, sizeof buf);
        if (n > 0) {
            fw_app_send(app, TANDEM_PROTO_TELEMETRY_FRAME_ID, buf, n);
        }
    }
    emit_trace(app, &out);
    struct tandem_proto_drive_cmd_t cmd = {
        .current1 = sat16(num_to_decimal(out.current[0], TANDEM_PROTO_DRIVE_CMD_CURRENT1_EXP10)),
        .current2 = sat16(num_to_decimal(out.current[1], TANDEM_PROTO_DRIVE_CMD_CURRENT2_EXP10)),
        .enable1 = out.enable[0],
        .enable2 = out.enable[1],
        .mode = 0,
        /* the cycle the command answers: the drives and the HIL match it to their SYNC */
        .alive = (uint8_t)(app->sync & 0xFu),
    };
    n = tandem_proto_drive_cmd_pack(buf, &cmd, sizeof buf);
    if (n > 0) {
        buf[5] = tandem_e2e_drive_cmd(buf, app->sync); /* the crc signal: byte 5 (tandem_e2e.h) */
        fw_app_send(app, TANDEM_PROTO_DRIVE_CMD_FRAME_ID, buf, n);
    }
}

static bool dlc_ok(fw_app_t *app, const hal_can_frame_t *f, unsigned len)
{
    if (f->dlc != len) {
        app->bad_dlcs++;
        return false;
    }
    return true;
}

/* whether a cyclic input (bit 0 drive1, 1 drive2, 2 sensors) is taken: the first of its kind in this
 * cycle, and fresh: its alive counter is the low 4 bits of this cycle's SYNC (docs/protocol.md), so a
 * stale copy of an earlier frame, repeated late, moves nothing */
static bool fresh_input(fw_app_t *app, uint8_t bit, uint8_t alive)
{
    if ((app->have & bit) || !app->synced || alive != (app->sync & 0xFu)) {
        app->repeated++;
        return false;
    }
    return true;
}

void fw_app_on_frame(fw_app_t *app, const hal_can_frame_t *f)
{
    switch (f->id) {
    case TANDEM_PROTO_SYNC_FRAME_ID: {
        struct tandem_proto_sync_t s;
        if (!dlc_ok(app, f, TANDEM_PROTO_SYNC_LENGTH) || tandem_proto_sync_unpack(&s, f->data, f->dlc) != 0) {
            return;
        }
        if (app->synced && !app->stepped) {
            run_step(app); /* last cycle's inputs never completed, and no deadline came */
        }
        app->synced = true;
        app->quiet_clocks = 0;
        app->sync = s.counter;
        app->have = 0;
        app->stepped = false;
        return;
    }
    case TANDEM_PROTO_SYNC_END_FRAME_ID: {
        struct tandem_proto_sync_end_t e;
        if (dlc_ok(app, f, TANDEM_PROTO_SYNC_END_LENGTH) && tandem_proto_sync_end_unpack(&e, f->data, f->dlc) == 0 &&
            e.counter == app->sync) {
            fw_app_tick(app); /* the lock-step master's deadline for this cycle */
        }
        return;
    }
    case TANDEM_PROTO_DRIVE1_FB_FRAME_ID:
    case TANDEM_PROTO_DRIVE2_FB_FRAME_ID: {
        struct tandem_proto_drive1_fb_t d;
        if (!dlc_ok(app, f, TANDEM_PROTO_DRIVE1_FB_LENGTH) || tandem_proto_drive1_fb_unpack(&d, f->data, f->dlc) != 0) {
            return;
        }
        int i = f->id == TANDEM_PROTO_DRIVE1_FB_FRAME_ID ? 0 : 1;
        if (!fresh_input(app, (uint8_t)(1u << i), d.alive)) {
            return;
        }
        app->in.enc[i] = d.enc_counts;
        app->in.drive_timeout[i] = d.timeout != 0;
        app->in.drive_fault[i] = d.fault != 0;
        app->have |= (uint8_t)(1u << i);
        break;
    }
    case TANDEM_PROTO_SENSORS_FRAME_ID: {
        struct tandem_proto_sensors_t s;
        if (!dlc_ok(app, f, TANDEM_PROTO_SENSORS_LENGTH) || tandem_proto_sensors_unpack(&s, f->data, f->dlc) != 0 ||
            !fresh_input(app, 4u, s.alive)) {
            return;
        }
        app->in.defl[0] = num_from_decimal(s.defl1, TANDEM_PROTO_SENSORS_DEFL1_EXP10);
        app->in.defl[1] = num_from_decimal(s.defl2, TANDEM_PROTO_SENSORS_DEFL2_EXP10);
        app->in.xm = num_from_decimal(s.payload_pos, TANDEM_PROTO_SENSORS_PAYLOAD_POS_EXP10);
        app->in.payload_present = s.payload_present != 0;
        app->have |= 4u;
        break;
    }
    case TANDEM_PROTO_HOST_CMD_FRAME_ID:
        if (dlc_ok(app, f, TANDEM_PROTO_HOST_CMD_LENGTH)) {
            if (app->cmd_count == FW_CMD_WINDOW) { /* the oldest never had its MAC */
                app->unauthenticated++;
                for (unsigned k = 1; k < FW_CMD_WINDOW; ++k) {
                    app->cmd_frames[k - 1u] = app->cmd_frames[k];
                }
                app->cmd_count--;
            }
            app->cmd_frames[app->cmd_count++] = *f; /* taken when its MAC follows */
        }
        return;
    case TANDEM_PROTO_HOST_CMD_MAC_FRAME_ID:
        if (dlc_ok(app, f, TANDEM_PROTO_HOST_CMD_MAC_LENGTH)) {
            fw_app_host_auth(app, f);
        }
        return;
    case TANDEM_PROTO_UDS_REQUEST_FRAME_ID: fw_diag_on_frame(app, f); return;
    case TANDEM_PROTO_DRIVE_CMD_FRAME_ID:
    case TANDEM_PROTO_UDS_RESPONSE_FRAME_ID:
    case TANDEM_PROTO_TELEMETRY_FRAME_ID:
    case TANDEM_PROTO_HOST_REPLY_FRAME_ID:
    case TANDEM_PROTO_HOST_REPLY_MAC_FRAME_ID:
    case TANDEM_PROTO_HB_CTRL_FRAME_ID:
    case TANDEM_PROTO_HB_CTRL_MAC_FRAME_ID:
    case TANDEM_PROTO_HB_DRIVE1_FRAME_ID:
    case TANDEM_PROTO_HB_DRIVE2_FRAME_ID:
    case TANDEM_PROTO_HB_SENSORS_FRAME_ID:
        return; /* known, not for us */
    default:
        app->unknown_ids++;
        return;
    }
    if (app->synced && !app->stepped && app->have == HAVE_ALL) {
        run_step(app);
    }
}

void fw_app_clock(fw_app_t *app)
{
    if (app->quiet_clocks < FW_HB_QUIET_MS / FW_HB_CLOCK_MS) {
        app->quiet_clocks++;
        return;
    }
    heartbeat(app, true); /* no SYNC master on the bus: the heartbeat on the node's own clock */
}

void fw_app_tick(fw_app_t *app)
{
    if (app->synced && !app->stepped) {
        run_step(app);
    }
}
