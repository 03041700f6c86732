#include "fw_app.h"

#include <stddef.h>

#include "tandem_proto.h"
#include "tandem_proto_meta.h"

#define HAVE_ALL 0x7u
/* the cyclic rates are the DBC's (GenMsgCycleTime), in control periods */
#define PERIOD_MS TANDEM_PROTO_SYNC_CYCLE_TIME_MS
#define NODE_CTRL_HB_EVERY (TANDEM_PROTO_HB_CTRL_CYCLE_TIME_MS / PERIOD_MS)
#define TELEMETRY_EVERY (TANDEM_PROTO_TELEMETRY_CYCLE_TIME_MS / PERIOD_MS)

/* the host command protocol, by the DBC's value tables */
enum {
    OP_PARAM_WRITE = TANDEM_PROTO_HOST_CMD_OPCODE_PARAM_WRITE_CHOICE,
    OP_PARAM_READ = TANDEM_PROTO_HOST_CMD_OPCODE_PARAM_READ_CHOICE,
    OP_MODE = TANDEM_PROTO_HOST_CMD_OPCODE_MODE_CHOICE,
    OP_MOVE = TANDEM_PROTO_HOST_CMD_OPCODE_MOVE_CHOICE,
    OP_INSERT = TANDEM_PROTO_HOST_CMD_OPCODE_INSERT_CHOICE,
    OP_STEP = TANDEM_PROTO_HOST_CMD_OPCODE_STEP_CHOICE,
};
enum {
    ST_OK = TANDEM_PROTO_HOST_REPLY_STATUS_OK_CHOICE,
    ST_UNKNOWN_PARAM = TANDEM_PROTO_HOST_REPLY_STATUS_UNKNOWN_PARAM_CHOICE,
    ST_OUT_OF_RANGE = TANDEM_PROTO_HOST_REPLY_STATUS_OUT_OF_RANGE_CHOICE,
    ST_WRONG_STATE = TANDEM_PROTO_HOST_REPLY_STATUS_WRONG_STATE_CHOICE,
    ST_UNKNOWN_OP = TANDEM_PROTO_HOST_REPLY_STATUS_UNKNOWN_OPCODE_CHOICE,
};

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

/* the reply status that names the limit a refused command would break */
static uint8_t refusal_status(ctl_limit_t limit)
{
    /* by the core's limit number (ctl_ctrl.h), the DBC's status */
    static const uint8_t status[] = {
        [CTL_LIMIT_PAD1_PUSH] = TANDEM_PROTO_HOST_REPLY_STATUS_REFUSED_PAD1_PUSH_CHOICE,
        [CTL_LIMIT_PAD2_PUSH] = TANDEM_PROTO_HOST_REPLY_STATUS_REFUSED_PAD2_PUSH_CHOICE,
        [CTL_LIMIT_FRICTION] = TANDEM_PROTO_HOST_REPLY_STATUS_REFUSED_FRICTION_CHOICE,
        [CTL_LIMIT_DEFLECTION1] = TANDEM_PROTO_HOST_REPLY_STATUS_REFUSED_DEFLECTION1_CHOICE,
        [CTL_LIMIT_DEFLECTION2] = TANDEM_PROTO_HOST_REPLY_STATUS_REFUSED_DEFLECTION2_CHOICE,
        [CTL_LIMIT_CURRENT1] = TANDEM_PROTO_HOST_REPLY_STATUS_REFUSED_CURRENT1_CHOICE,
        [CTL_LIMIT_CURRENT2] = TANDEM_PROTO_HOST_REPLY_STATUS_REFUSED_CURRENT2_CHOICE,
        [CTL_LIMIT_TRAVEL] = TANDEM_PROTO_HOST_REPLY_STATUS_REFUSED_TRAVEL_CHOICE,
        [CTL_LIMIT_ARMS_NOT_FASTER] = TANDEM_PROTO_HOST_REPLY_STATUS_REFUSED_ARMS_NOT_FASTER_CHOICE,
        [CTL_LIMIT_OBSERVER] = TANDEM_PROTO_HOST_REPLY_STATUS_REFUSED_OBSERVER_TOO_SLOW_CHOICE,
        [CTL_LIMIT_SAMPLING] = TANDEM_PROTO_HOST_REPLY_STATUS_REFUSED_TOO_FAST_FOR_PERIOD_CHOICE,
        [CTL_LIMIT_SPRING_STIFF] = TANDEM_PROTO_HOST_REPLY_STATUS_REFUSED_SPRING_TOO_STIFF_CHOICE,
        [CTL_LIMIT_SPRING_VISCOUS] = TANDEM_PROTO_HOST_REPLY_STATUS_REFUSED_SPRING_TOO_VISCOUS_CHOICE,
    };
    const unsigned i = (unsigned)limit;
    return i < sizeof status && status[i] ? status[i] : TANDEM_PROTO_HOST_REPLY_STATUS_REFUSED_PLAN_CHOICE;
}

/* a wire integer clamped to a signed 16-bit signal */
static int16_t sat16(int32_t v) { return (int16_t)(v > INT16_MAX ? INT16_MAX : (v < INT16_MIN ? INT16_MIN : v)); }

static void send(fw_app_t *app, uint32_t id, const uint8_t *data, int len)
{
    hal_can_frame_t f = {.id = id, .dlc = (uint8_t)len};
    for (int i = 0; i < len && i < 8; ++i) {
        f.data[i] = data[i];
    }
    app->hooks.send(app->hooks.ctx, &f);
}

static void reconfigure(fw_app_t *app)
{
    ctl_ctrl_configure(&app->params, num_ratio(PERIOD_MS, 1000), &app->cfg);
}

/* the heartbeat: the controller's state and fault code, as last reported */
static void heartbeat(fw_app_t *app)
{
    struct tandem_proto_hb_ctrl_t hb = {.state = (uint8_t)app->st.mode, .fault = (uint8_t)app->st.fault};
    uint8_t buf[8];
    int n = tandem_proto_hb_ctrl_pack(buf, &hb, sizeof buf);
    if (n > 0) {
        send(app, TANDEM_PROTO_HB_CTRL_FRAME_ID, buf, n);
    }
    app->hb_mode = app->st.mode;
    app->hb_fault = app->st.fault;
}

void fw_app_init(fw_app_t *app, const fw_hooks_t *hooks, const ctl_params_t *p)
{
    *app = (fw_app_t){0};
    app->hooks = *hooks;
    if (p) {
        app->params = *p;
    } else {
        ctl_params_defaults(&app->params);
    }
    reconfigure(app);
    ctl_ctrl_init(&app->st);
    /* boot-up heartbeat (as CANopen's boot-up message): the node is on the bus */
    heartbeat(app);
}

void fw_app_set_applied(fw_app_t *app, int32_t ma1, int32_t ma2)
{
    app->st.u_prev[0] = num_mul(num_from_decimal(ma1, TANDEM_PROTO_DRIVE_CMD_CURRENT1_EXP10), app->cfg.force_per_amp);
    app->st.u_prev[1] = num_mul(num_from_decimal(ma2, TANDEM_PROTO_DRIVE_CMD_CURRENT2_EXP10), app->cfg.force_per_amp);
}

/* num (N or m) as decimal micro-units for a reply */
static int32_t micro(num_t v)
{
    int64_t n = num_to_nano(v) / 1000;
    return n > INT32_MAX ? INT32_MAX : (n < INT32_MIN ? INT32_MIN : (int32_t)n);
}

static void reply(fw_app_t *app, uint8_t op, uint8_t seq, uint8_t status, uint8_t index, int32_t m, int8_t e)
{
    struct tandem_proto_host_reply_t r = {.opcode = op, .seq = seq, .status = status, .index = index,
                                          .exp10 = e, .mantissa = m};
    uint8_t buf[8];
    int n = tandem_proto_host_reply_pack(buf, &r, sizeof buf);
    if (n > 0) {
        send(app, TANDEM_PROTO_HOST_REPLY_FRAME_ID, buf, n);
    }
}

/* a refusal: the limit and the shortfall, then when along the plan it would break */
static void refuse(fw_app_t *app, const struct tandem_proto_host_cmd_t *c, const ctl_grasp_report_t *rep)
{
    num_t short_by = num_abs(num_sub(rep->required, rep->value));
    reply(app, c->opcode, c->seq, refusal_status(rep->limit), 0, micro(short_by), -6);
    reply(app, c->opcode, c->seq, TANDEM_PROTO_HOST_REPLY_STATUS_REFUSAL_AT_CHOICE, 0, micro(rep->at_time), -6);
}

static void on_host_cmd(fw_app_t *app, const struct tandem_proto_host_cmd_t *c)
{
    num_t value = num_from_decimal(c->mantissa, c->exp10);
    ctl_grasp_report_t rep;
    bool wrong = false;
    switch (c->opcode) {
    case OP_PARAM_WRITE: {
        if (c->index < CTL_PARAM_COUNT && c->index != P_CTL_F_IN && ctl_ctrl_moving(app->st.mode)) {
            /* the model and the gains change only while nothing follows a plan */
            reply(app, c->opcode, c->seq, ST_WRONG_STATE, c->index, c->mantissa, c->exp10);
            break;
        }
        if (c->index < CTL_PARAM_COUNT && !ctl_ctrl_param_allowed(&app->cfg, &app->st, c->index, value, &rep)) {
            refuse(app, c, &rep);
            break;
        }
        ctl_param_status_t s = ctl_params_write(&app->params, c->index, c->mantissa, c->exp10);
        if (s == CTL_PARAM_OK) {
            reconfigure(app);
            ctl_ctrl_param_changed(&app->cfg, &app->st, c->index);
        }
        reply(app, c->opcode, c->seq, s == CTL_PARAM_OK ? ST_OK : (s == CTL_PARAM_UNKNOWN ? ST_UNKNOWN_PARAM : ST_OUT_OF_RANGE),
              c->index, c->mantissa, c->exp10);
        break;
    }
    case OP_PARAM_READ:
        if (c->index >= CTL_PARAM_COUNT) {
            reply(app, c->opcode, c->seq, ST_UNKNOWN_PARAM, c->index, 0, 0);
        } else {
            reply(app, c->opcode, c->seq, ST_OK, c->index, app->params.mant[c->index], app->params.exp10[c->index]);
        }
        break;
    case OP_MODE: {
        bool known = c->mantissa >= 0 && c->mantissa <= CTL_MODE_SAFE_HOLD && c->exp10 == 0;
        bool ok = known && ctl_ctrl_request_mode(&app->cfg, &app->st, (ctl_mode_t)c->mantissa, &rep, &wrong);
        if (ok || !known || wrong) {
            reply(app, c->opcode, c->seq, ok ? ST_OK : ST_WRONG_STATE, (uint8_t)app->st.mode, c->mantissa, c->exp10);
        } else {
            refuse(app, c, &rep);
        }
        break;
    }
    case OP_MOVE:
    case OP_INSERT:
    case OP_STEP: {
        bool ok = ctl_ctrl_request_move(&app->cfg, &app->st, value, c->opcode == OP_INSERT, c->opcode == OP_STEP, &rep, &wrong);
        if (ok) {
            reply(app, c->opcode, c->seq, ST_OK, 0, c->mantissa, c->exp10);
        } else if (wrong) {
            reply(app, c->opcode, c->seq, ST_WRONG_STATE, (uint8_t)app->st.mode, c->mantissa, c->exp10);
        } else {
            refuse(app, c, &rep);
        }
        break;
    }
    default:
        reply(app, c->opcode, c->seq, ST_UNKNOWN_OP, c->index, c->mantissa, c->exp10);
        break;
    }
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
    if (app->steps % NODE_CTRL_HB_EVERY == 0 || app->st.mode != app->hb_mode || app->st.fault != app->hb_fault) {
        heartbeat(app);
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
            send(app, TANDEM_PROTO_TELEMETRY_FRAME_ID, buf, n);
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
        send(app, TANDEM_PROTO_DRIVE_CMD_FRAME_ID, buf, n);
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
        app->in.enc[i] = d.enc_counts;
        app->in.drive_timeout[i] = d.timeout != 0;
        app->in.drive_fault[i] = d.fault != 0;
        app->have |= (uint8_t)(1u << i);
        break;
    }
    case TANDEM_PROTO_SENSORS_FRAME_ID: {
        struct tandem_proto_sensors_t s;
        if (!dlc_ok(app, f, TANDEM_PROTO_SENSORS_LENGTH) || tandem_proto_sensors_unpack(&s, f->data, f->dlc) != 0) {
            return;
        }
        app->in.defl[0] = num_from_decimal(s.defl1, TANDEM_PROTO_SENSORS_DEFL1_EXP10);
        app->in.defl[1] = num_from_decimal(s.defl2, TANDEM_PROTO_SENSORS_DEFL2_EXP10);
        app->in.xm = num_from_decimal(s.payload_pos, TANDEM_PROTO_SENSORS_PAYLOAD_POS_EXP10);
        app->in.payload_present = s.payload_present != 0;
        app->have |= 4u;
        break;
    }
    case TANDEM_PROTO_HOST_CMD_FRAME_ID: {
        struct tandem_proto_host_cmd_t c;
        if (!dlc_ok(app, f, TANDEM_PROTO_HOST_CMD_LENGTH) || tandem_proto_host_cmd_unpack(&c, f->data, f->dlc) != 0) {
            return;
        }
        on_host_cmd(app, &c);
        return;
    }
    case TANDEM_PROTO_UDS_REQUEST_FRAME_ID: fw_diag_on_frame(app, f); return;
    case TANDEM_PROTO_DRIVE_CMD_FRAME_ID:
    case TANDEM_PROTO_UDS_RESPONSE_FRAME_ID:
    case TANDEM_PROTO_TELEMETRY_FRAME_ID:
    case TANDEM_PROTO_HOST_REPLY_FRAME_ID:
    case TANDEM_PROTO_HB_CTRL_FRAME_ID:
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

void fw_app_tick(fw_app_t *app)
{
    if (app->synced && !app->stepped) {
        run_step(app);
    }
}
