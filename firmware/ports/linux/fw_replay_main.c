/* tandem_fw_replay_NUMERIC STREAM FRAMES_OUT [COST_OUT]: the host side of the
 * target replay (fw_replay.h): the node of this numeric build on a recorded
 * input stream, its outputs written where the emulated board writes its own.
 * The host has no instruction clock: its cost file holds zeros. */
#include <stdio.h>

#include "fw_replay.h"
#include "fw_app.h" /* the node, whose contract with a port (port.h) this honours */

typedef struct {
    FILE *in, *out[2];
} files_t;

static int rd(void *ctx, void *buf, uint32_t n) { return fread(buf, 1, n, ((files_t *)ctx)->in) == n ? 0 : -1; }

static int wr(void *ctx, int which, const void *buf, uint32_t n)
{
    FILE *f = ((files_t *)ctx)->out[which];
    return !f || n == 0 || fwrite(buf, 1, n, f) == n ? 0 : -1;
}

int main(int argc, char **argv)
{
    if (argc < 3 || argc > 4) {
        fprintf(stderr, "usage: %s STREAM FRAMES_OUT [COST_OUT]\n", argv[0]);
        return 2;
    }
    files_t f = {fopen(argv[1], "rb"), {fopen(argv[2], "wb"), argc > 3 ? fopen(argv[3], "wb") : NULL}};
    if (!f.in || !f.out[0] || (argc > 3 && !f.out[1])) {
        fprintf(stderr, "%s: cannot open %s\n", argv[0], !f.in ? argv[1] : !f.out[0] ? argv[2] : argv[3]);
        return 2;
    }
    static fw_app_t app;
    const fw_replay_io_t io = {rd, wr, NULL, &f};
    uint32_t cycles = 0;
    const fw_replay_status_t s = fw_replay_run(&app, &io, &cycles);
    int bad = fclose(f.out[0]) != 0 || (f.out[1] && fclose(f.out[1]) != 0);
    fclose(f.in);
    if (s != FW_REPLAY_OK || bad) {
        fprintf(stderr, "%s: after %u cycles: %s\n", argv[0], (unsigned)cycles,
                bad ? "an output could not be written" : fw_replay_status_text(s));
        return 1;
    }
    printf("%u cycles replayed\n", (unsigned)cycles);
    return 0;
}
