#include "fw_app.h"

#include <stddef.h>

#include "tandem_proto.h"

#define HAVE_ALL 0x7u
#define NODE_CTRL_HB_EVERY 100u  /* 10 Hz at 1 kHz */
#define TELEMETRY_EVERY 10u      /* 100 Hz */

enum { OP_PARAM_WRITE = 1, OP_PARAM_READ = 2, OP_MODE = 3, OP_MOVE = 4, OP_INSERT = 5, OP_STEP = 6 };
enum { ST_OK = 0, ST_UNKNOWN_PARAM = 1, ST_OUT_OF_RANGE = 2, ST_WRONG_STATE = 3, ST_REFUSED = 4, ST_UNKNOWN_OP = 5 };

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
    ctl_ctrl_configure(&app->params, num_ratio(1, 1000), &app->cfg);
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
    struct tandem_proto_hb_ctrl_t hb = {.state = (uint8_t)CTL_MODE_IDLE, .fault = 0};
    uint8_t buf[8];
    int n = tandem_proto_hb_ctrl_pack(buf, &hb, sizeof buf);
    if (n > 0) {
        send(app, TANDEM_PROTO_HB_CTRL_FRAME_ID, buf, n);
    }
}

void fw_app_set_applied(fw_app_t *app, int32_t ma1, int32_t ma2)
{
    app->st.u_prev[0] = num_mul(num_from_decimal(ma1, -3), app->cfg.force_per_amp);
    app->st.u_prev[1] = num_mul(num_from_decimal(ma2, -3), app->cfg.force_per_amp);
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

static void on_host_cmd(fw_app_t *app, const struct tandem_proto_host_cmd_t *c)
{
    num_t value = num_from_decimal(c->mantissa, c->exp10);
    switch (c->opcode) {
    case OP_PARAM_WRITE: {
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
        bool ok = c->mantissa >= 0 && c->mantissa <= CTL_MODE_FAULT && c->exp10 == 0 &&
                  ctl_ctrl_request_mode(&app->cfg, &app->st, (ctl_mode_t)c->mantissa);
        reply(app, c->opcode, c->seq, ok ? ST_OK : ST_WRONG_STATE, (uint8_t)app->st.mode, c->mantissa, c->exp10);
        break;
    }
    case OP_MOVE:
    case OP_INSERT:
    case OP_STEP: {
        ctl_grasp_report_t rep;
        bool wrong = false;
        bool ok = ctl_ctrl_request_move(&app->cfg, &app->st, value, c->opcode == OP_INSERT, c->opcode == OP_STEP, &rep, &wrong);
        if (ok) {
            reply(app, c->opcode, c->seq, ST_OK, 0, c->mantissa, c->exp10);
        } else if (wrong) {
            reply(app, c->opcode, c->seq, ST_WRONG_STATE, (uint8_t)app->st.mode, c->mantissa, c->exp10);
        } else {
            /* refused: which limit, and by how much (micro-newtons, or seconds for a bad plan) */
            reply(app, c->opcode, c->seq, ST_REFUSED, (uint8_t)rep.limit, micro(num_sub(rep.required, rep.value)), -6);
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

static void run_step(fw_app_t *app, bool complete)
{
    app->in.complete = complete;
    ctl_outputs_t out;
    ctl_ctrl_step(&app->cfg, &app->st, &app->in, &out);
    app->stepped = true;
    app->steps++;
    uint8_t buf[8];
    int n;
    if (app->steps % NODE_CTRL_HB_EVERY == 0) {
        struct tandem_proto_hb_ctrl_t hb = {.state = (uint8_t)app->st.mode, .fault = (uint8_t)app->st.fault};
        n = tandem_proto_hb_ctrl_pack(buf, &hb, sizeof buf);
        if (n > 0) {
            send(app, TANDEM_PROTO_HB_CTRL_FRAME_ID, buf, n);
        }
    }
    if (app->steps % TELEMETRY_EVERY == 0) {
        const ctl_ctrl_tel_t *t = &app->st.tel;
        struct tandem_proto_telemetry_t tm = {
            .payload_err = (int16_t)num_to_int(num_mul(t->law.em, num_from_int(1000000))),
            .f1 = (int16_t)num_to_int(num_mul(t->law.fd[0], num_from_int(1000))),
            .f2 = (int16_t)num_to_int(num_mul(t->law.fd[1], num_from_int(1000))),
            .mode = (uint8_t)app->st.mode,
            .fault = (uint8_t)app->st.fault,
            .alive = app->alive,
        };
        n = tandem_proto_telemetry_pack(buf, &tm, sizeof buf);
        if (n > 0) {
            send(app, TANDEM_PROTO_TELEMETRY_FRAME_ID, buf, n);
        }
    }
    emit_trace(app, &out);
    struct tandem_proto_drive_cmd_t cmd = {
        .current1 = (int16_t)out.current_ma[0],
        .current2 = (int16_t)out.current_ma[1],
        .enable1 = out.enable[0],
        .enable2 = out.enable[1],
        .mode = 0,
        .alive = app->alive,
    };
    app->alive = (uint8_t)((app->alive + 1u) & 0xFu);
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
            run_step(app, false); /* last cycle's inputs never completed */
        }
        app->synced = true;
        app->sync = s.counter;
        app->have = 0;
        app->stepped = false;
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
        app->in.drive_status[i] = d.status;
        app->have |= (uint8_t)(1u << i);
        break;
    }
    case TANDEM_PROTO_SENSORS_FRAME_ID: {
        struct tandem_proto_sensors_t s;
        if (!dlc_ok(app, f, TANDEM_PROTO_SENSORS_LENGTH) || tandem_proto_sensors_unpack(&s, f->data, f->dlc) != 0) {
            return;
        }
        app->in.defl_um[0] = s.defl1;
        app->in.defl_um[1] = s.defl2;
        app->in.xm_um = s.payload_pos;
        app->in.sens_status = s.status;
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
    case TANDEM_PROTO_DRIVE_CMD_FRAME_ID:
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
        run_step(app, true);
    }
}
