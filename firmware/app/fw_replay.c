#include "fw_replay.h"

#include "tandem_proto.h"

typedef struct {
    uint32_t id;
    uint8_t dlc, pad[3];
    uint8_t data[8];
} wire_frame_t;
_Static_assert(sizeof(wire_frame_t) == 16, "the stream's frame is 16 bytes");

typedef struct {
    wire_frame_t f[FW_REPLAY_MAX_OUT];
    uint32_t n, overflow;
} out_t;

static void capture(void *ctx, const hal_can_frame_t *f)
{
    out_t *o = ctx;
    if (o->n >= FW_REPLAY_MAX_OUT) {
        ++o->overflow;
        return;
    }
    wire_frame_t *w = &o->f[o->n++];
    *w = (wire_frame_t){.id = f->id, .dlc = f->dlc};
    for (uint32_t k = 0; k < 8u; ++k) {
        w->data[k] = k < f->dlc ? f->data[k] : 0u;
    }
}

static uint32_t now(const fw_replay_io_t *io) { return io->clock ? io->clock(io->ctx) : 0u; }

static fw_replay_status_t load_params(const fw_replay_io_t *io, uint32_t n, ctl_params_t *p)
{
    ctl_params_defaults(p);
    for (uint32_t i = 0; i < n; ++i) {
        struct {
            char name[FW_REPLAY_NAME_LEN];
            int32_t m, e;
        } rec;
        if (io->read(io->ctx, &rec, sizeof rec) != 0) {
            return FW_REPLAY_BAD_STREAM;
        }
        rec.name[FW_REPLAY_NAME_LEN - 1u] = 0;
        const int32_t idx = ctl_param_find(rec.name);
        if (idx < 0 || rec.e < -128 || rec.e > 127 ||
            ctl_params_write(p, (uint32_t)idx, rec.m, (int8_t)rec.e) != CTL_PARAM_OK) {
            return FW_REPLAY_BAD_PARAM;
        }
    }
    return FW_REPLAY_OK;
}

fw_replay_status_t fw_replay_run(fw_app_t *app, const fw_replay_io_t *io, uint32_t *cycles)
{
    *cycles = 0;
    uint32_t head[4];
    if (io->read(io->ctx, head, sizeof head) != 0 || head[0] != FW_REPLAY_MAGIC || head[1] > 4096u) {
        return FW_REPLAY_BAD_STREAM;
    }
    ctl_params_t p;
    fw_replay_status_t s = load_params(io, head[1], &p);
    if (s != FW_REPLAY_OK) {
        return s;
    }
    static struct {
        uint8_t key[16];
        uint32_t session;
    } key;
    if ((head[3] & FW_REPLAY_KEYED) && io->read(io->ctx, &key, sizeof key) != 0) {
        return FW_REPLAY_BAD_STREAM;
    }
    static out_t out;
    const fw_hooks_t hooks = {.send = capture, .trace = 0, .ctx = &out,
                              .key = (head[3] & FW_REPLAY_KEYED) ? key.key : 0, .session = key.session};
    out.n = out.overflow = 0;
    fw_app_init(app, &hooks, &p);
    out.n = 0; /* what the node says at start-up is not a cycle's */
    for (uint32_t c = 0; c < head[2]; ++c) {
        struct {
            uint32_t n;
            int32_t ma1, ma2;
            uint32_t has_applied;
        } cyc;
        if (io->read(io->ctx, &cyc, sizeof cyc) != 0 || cyc.n > 64u) {
            return FW_REPLAY_BAD_STREAM;
        }
        if ((head[3] & FW_REPLAY_APPLIED) && cyc.has_applied) {
            fw_app_set_applied(app, cyc.ma1, cyc.ma2);
        }
        uint32_t cost[3] = {0, 0, 0};
        for (uint32_t k = 0; k < cyc.n; ++k) {
            wire_frame_t w;
            if (io->read(io->ctx, &w, sizeof w) != 0 || w.dlc > 8u) {
                return FW_REPLAY_BAD_STREAM;
            }
            hal_can_frame_t f = {.id = w.id, .dlc = w.dlc};
            for (uint32_t b = 0; b < 8u; ++b) {
                f.data[b] = w.data[b];
            }
            cost[2] |= app->st.job.active ? 1u : 0u; /* a slice of a move's check may run in this frame */
            const uint32_t t0 = now(io);
            fw_app_on_frame(app, &f);
            /* a host request: a command is taken (its MAC checked) when its MAC frame comes */
            const bool host = w.id == TANDEM_PROTO_HOST_CMD_FRAME_ID || w.id == TANDEM_PROTO_HOST_CMD_MAC_FRAME_ID;
            cost[host ? 1 : 0] += now(io) - t0;
        }
        if (out.overflow) {
            return FW_REPLAY_TOO_MANY_OUT;
        }
        if (io->write(io->ctx, FW_REPLAY_FRAMES, &out.n, sizeof out.n) != 0 ||
            io->write(io->ctx, FW_REPLAY_FRAMES, out.f, out.n * (uint32_t)sizeof out.f[0]) != 0 ||
            io->write(io->ctx, FW_REPLAY_COST, cost, sizeof cost) != 0) {
            return FW_REPLAY_WRITE_FAILED;
        }
        out.n = 0;
        *cycles = c + 1u;
    }
    return FW_REPLAY_OK;
}

const char *fw_replay_status_text(fw_replay_status_t s)
{
    switch (s) {
    case FW_REPLAY_OK: return "ok";
    case FW_REPLAY_BAD_STREAM: return "the stream is short or malformed";
    case FW_REPLAY_BAD_PARAM: return "a parameter is unknown or out of range";
    case FW_REPLAY_WRITE_FAILED: return "an output could not be written";
    case FW_REPLAY_TOO_MANY_OUT: return "the node sent more frames in one cycle than the replay holds";
    }
    return "?";
}
