/* fw_replay.h - the controller node driven by a recorded input stream, the
 * same on every port: the host executables (ports/linux/fw_replay_main.c) and
 * the emulated Cortex-M4 (ports/cortexm/replay_an386.c) run this one loop on
 * one stream, so their outputs can be compared byte for byte.
 *
 * The stream (little-endian, written by `tandem_hil replay LOG --export`):
 *   header  u32 magic "TRP1", u32 n_params, u32 n_cycles, u32 flags
 *           (bit 0: feed the recorded applied currents to the observers, as
 *           the cross-build replay does; bit 1: a key follows)
 *   param   char name[48] (NUL-padded), i32 mantissa, i32 exponent: written
 *           over the schema's defaults, range-checked like a HOST_CMD write
 *   key     (flag bit 1, after the parameters) u8 key[16], u32 session: the
 *           bus key and the session the run's controller had (port.h), so
 *           that the host commands in the stream are taken as they were; a
 *           stream with a key is as secret as the key file (written mode 600)
 *   cycle   u32 n_frames, i32 applied_ma1, i32 applied_ma2, u32 has_applied,
 *           then n_frames frames: u32 id, u8 dlc, u8 pad[3], u8 data[8]
 * The outputs, per cycle:
 *   frames  u32 n, then the n frames the node sent (same 16-byte layout)
 *   cost    u32 control, u32 host, u32 checking: the port's clock counted
 *           over the cycle's input frames (the control step among them) and
 *           over its host requests, in the clock's units; checking is 1 in
 *           a cycle that carried a slice of a move's grasp check */
#ifndef FW_REPLAY_H
#define FW_REPLAY_H

#include "fw_app.h"

#define FW_REPLAY_MAGIC 0x31505254u /* "TRP1" */
#define FW_REPLAY_NAME_LEN 48u
#define FW_REPLAY_MAX_OUT 32u       /* frames a node may send in one cycle */

enum { FW_REPLAY_FRAMES = 0, FW_REPLAY_COST = 1 };
enum { FW_REPLAY_APPLIED = 1u, FW_REPLAY_KEYED = 2u }; /* the header's flags */

typedef struct {
    int (*read)(void *ctx, void *buf, uint32_t n);                    /* 0: all n bytes read */
    int (*write)(void *ctx, int which, const void *buf, uint32_t n);  /* 0: all written */
    uint32_t (*clock)(void *ctx);                                     /* free-running, or NULL */
    void *ctx;
} fw_replay_io_t;

typedef enum {
    FW_REPLAY_OK = 0,
    FW_REPLAY_BAD_STREAM = -1,   /* short read, bad magic, a count out of range */
    FW_REPLAY_BAD_PARAM = -2,    /* unknown name, or out of the schema's range */
    FW_REPLAY_WRITE_FAILED = -3,
    FW_REPLAY_TOO_MANY_OUT = -4, /* the node sent more than FW_REPLAY_MAX_OUT in a cycle */
} fw_replay_status_t;

/* Replay the whole stream through a node held in *app; *cycles counts the
 * cycles done (also on failure). */
fw_replay_status_t fw_replay_run(fw_app_t *app, const fw_replay_io_t *io, uint32_t *cycles);

/* The text of a status, for the port's message. */
const char *fw_replay_status_text(fw_replay_status_t s);

#endif
