/* fw_host_cmd.c - the node's answers to HOST_CMD (tandem.dbc): parameter
 * reads and writes, mode requests, moves, insertions and steps, each answered
 * on HOST_REPLY; a move is answered once its grasp check, carried on a slice
 * per cycle, is through. A command is taken only with its HOST_CMD_MAC, and
 * every reply is followed by its HOST_REPLY_MAC (tandem_mac.h). */
#include "fw_app.h"
#include "fw_app_priv.h"
#include "tandem_proto_meta.h"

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
    ST_NOT_HOST = TANDEM_PROTO_HOST_REPLY_STATUS_NOT_HOST_CHOICE,
    ST_NOT_AUTHENTICATED = TANDEM_PROTO_HOST_REPLY_STATUS_NOT_AUTHENTICATED_CHOICE,
    ST_STALE = TANDEM_PROTO_HOST_REPLY_STATUS_STALE_CHOICE,
    ST_NO_KEY = TANDEM_PROTO_HOST_REPLY_STATUS_NO_KEY_CHOICE,
};
/* the three MAC frames have one layout: HOST_CMD_MAC's pack and unpack serve them all */
_Static_assert(TANDEM_PROTO_HOST_CMD_MAC_LENGTH == TANDEM_PROTO_HOST_REPLY_MAC_LENGTH &&
                   TANDEM_PROTO_HOST_CMD_MAC_LENGTH == TANDEM_PROTO_HB_CTRL_MAC_LENGTH,
               "MAC frames: one layout");
/* the largest freshness a host may use: a STALE reply carries the last taken as a signed value */
#define FRESH_MAX 0x7FFFFFFFu

/* the reply status that names the limit a refused command would break */
static uint8_t refusal_status(ctl_limit_t limit)
{
    /* by the core's limit number (ctl_preflight.h), the DBC's status */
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
        [CTL_LIMIT_LAW_UNSTABLE] = TANDEM_PROTO_HOST_REPLY_STATUS_REFUSED_LAW_UNSTABLE_CHOICE,
    };
    const unsigned i = (unsigned)limit;
    return i < sizeof status && status[i] ? status[i] : TANDEM_PROTO_HOST_REPLY_STATUS_REFUSED_PLAN_CHOICE;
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
        /* the MAC binds the reply to the command it answers: its freshness */
        fw_app_send_authenticated(app, TANDEM_PROTO_HOST_REPLY_FRAME_ID, buf, n, TANDEM_PROTO_HOST_REPLY_MAC_FRAME_ID,
                                  app->reply_fresh);
    }
}

void fw_app_host_auth(fw_app_t *app, const hal_can_frame_t *f)
{
    struct tandem_proto_host_cmd_mac_t m;
    struct tandem_proto_host_cmd_t c;
    if (app->cmd_count == 0 || tandem_proto_host_cmd_mac_unpack(&m, f->data, f->dlc) != 0) {
        app->unauthenticated++; /* a MAC with no command before it */
        return;
    }
    /* the waiting command it authenticates, newest first */
    int k = -1;
    for (unsigned i = app->cmd_count; app->keyed && i-- > 0;) {
        const hal_can_frame_t *w = &app->cmd_frames[i];
        if (tandem_mac_frame(&app->key, (uint16_t)w->id, w->data, w->dlc, app->hooks.session, m.fresh) == m.mac) {
            k = (int)i;
            break;
        }
    }
    /* the refusals below answer whoever asked (no state changes); their MAC, where there is one, lets a
     * keyed host trust the session or the freshness they carry */
    app->reply_fresh = m.fresh;
    if (k < 0) {
        /* none: every waiting command is refused (a host that does not know the session yet learns it, whoever
         * else sent a command between its own and its MAC), and the window is empty again */
        for (unsigned i = 0; i < app->cmd_count; ++i) {
            if (tandem_proto_host_cmd_unpack(&c, app->cmd_frames[i].data, app->cmd_frames[i].dlc) == 0) {
                app->unauthenticated++;
                if (app->keyed) {
                    reply(app, c.opcode, c.seq, ST_NOT_AUTHENTICATED, c.index, (int32_t)app->hooks.session, 0);
                } else {
                    reply(app, c.opcode, c.seq, ST_NO_KEY, c.index, 0, 0);
                }
            }
        }
        app->cmd_count = 0;
        return;
    }
    const hal_can_frame_t cf = app->cmd_frames[k];
    for (unsigned i = (unsigned)k + 1u; i < app->cmd_count; ++i) {
        app->cmd_frames[i - 1u] = app->cmd_frames[i];
    }
    app->cmd_count--;
    if (tandem_proto_host_cmd_unpack(&c, cf.data, cf.dlc) != 0) {
        return;
    }
    if (m.fresh <= app->host_fresh || m.fresh > FRESH_MAX) {
        app->unauthenticated++; /* a replay, or a host that lost count: it learns the last taken */
        reply(app, c.opcode, c.seq, ST_STALE, c.index, (int32_t)app->host_fresh, 0);
        return;
    }
    app->host_fresh = m.fresh;
    fw_app_host_cmd(app, &c);
}

/* a refusal: the limit and the shortfall, then when along the plan it would break */
static void refuse(fw_app_t *app, const struct tandem_proto_host_cmd_t *c, const ctl_grasp_report_t *rep)
{
    num_t short_by = num_abs(num_sub(rep->required, rep->value));
    reply(app, c->opcode, c->seq, refusal_status(rep->limit), 0, micro(short_by), -6);
    reply(app, c->opcode, c->seq, TANDEM_PROTO_HOST_REPLY_STATUS_REFUSAL_AT_CHOICE, 0, micro(rep->at_time), -6);
}

void fw_app_host_cmd(fw_app_t *app, const struct tandem_proto_host_cmd_t *c)
{
    if (c->host != (uint8_t)num_to_int(app->params.v[P_CTL_HOST_NODE])) {
        /* not from the configured host node: answered (the reply carries the sender's id, so that no other
         * host takes it for its own), counted, nothing changed (a stray tool, a second HIL, a script) */
        app->foreign_cmds++;
        reply(app, c->opcode, c->seq, ST_NOT_HOST, c->index, c->host, 0);
        return;
    }
    num_t value = num_from_decimal(c->mantissa, c->exp10);
    ctl_grasp_report_t rep;
    bool wrong = false;
    switch (c->opcode) {
    case OP_PARAM_WRITE: {
        if (c->index == P_CTL_HOST_NODE) {
            /* who may command is set with the controller's parameters at start, never over the bus */
            reply(app, c->opcode, c->seq, ST_WRONG_STATE, c->index, c->mantissa, c->exp10);
            break;
        }
        if (c->index == P_CTL_LAW && !ctl_mode_props(app->st.mode)->law_writable) {
            /* another law takes over only with nothing held: its hand targets differ from this one's */
            reply(app, c->opcode, c->seq, ST_WRONG_STATE, c->index, c->mantissa, c->exp10);
            break;
        }
        if (c->index == P_CTL_LAW && !(num_from_int(num_to_int(value)) == value)) {
            reply(app, c->opcode, c->seq, ST_OUT_OF_RANGE, c->index, c->mantissa, c->exp10); /* laws are numbered */
            break;
        }
        if (c->index < CTL_PARAM_COUNT &&
            (app->st.job.active || (c->index != P_CTL_F_IN && ctl_mode_props(app->st.mode)->follows_plan))) {
            /* the model and the gains change only while nothing follows a plan (or is being checked) */
            reply(app, c->opcode, c->seq, ST_WRONG_STATE, c->index, c->mantissa, c->exp10);
            break;
        }
        if (c->index < CTL_PARAM_COUNT && !ctl_ctrl_param_allowed(&app->cfg, &app->st, c->index, value, &rep)) {
            refuse(app, c, &rep);
            break;
        }
        ctl_param_status_t s = ctl_params_write(&app->params, c->index, c->mantissa, c->exp10);
        if (s == CTL_PARAM_OK) {
            fw_app_reconfigure(app);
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
        if (ok && app->st.job.active) {
            app->move_cmd = *c; /* answered when its check is through (fw_app_check_move) */
            app->move_fresh = app->reply_fresh;
        } else if (ok) {
            reply(app, c->opcode, c->seq, ST_OK, 0, c->mantissa, c->exp10); /* a step: taken at once */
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

/* a slice of a requested move's grasp check, before the cycle's step: the
 * reply goes out in the cycle the move starts (or is refused) */
void fw_app_check_move(fw_app_t *app)
{
    const struct tandem_proto_host_cmd_t *c = &app->move_cmd;
    ctl_grasp_report_t rep;
    app->reply_fresh = app->move_fresh;
    switch (ctl_ctrl_continue_move(&app->cfg, &app->st, &rep)) {
    case CTL_MOVE_CHECKING: break;
    case CTL_MOVE_STARTED: reply(app, c->opcode, c->seq, ST_OK, 0, c->mantissa, c->exp10); break;
    case CTL_MOVE_REFUSED: refuse(app, c, &rep); break;
    case CTL_MOVE_ABANDONED: reply(app, c->opcode, c->seq, ST_WRONG_STATE, (uint8_t)app->st.mode, c->mantissa, c->exp10);
    }
}

