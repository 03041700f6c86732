/* libFuzzer target: the controller node (fw_app_on_frame, fw_app_tick) on any
 * sequence of frames. The input is records of 11 bytes: an id selector (the
 * node's ids, or any 11-bit id), a dlc (any, 0-15 clamped to 8 by the port
 * contract's frame type), 8 data bytes, and a flags byte (bit 0: the tick
 * after this frame; bit 1: a HOST_CMD gets the host node's id, so that the
 * commands behind it are reached, not only their refusal). Built for both
 * numeric builds, under ASan and UBSan: no input may crash, read out of
 * bounds or overflow. */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "fw_app.h"
#include "tandem_proto.h"

static void drop(void *ctx, const hal_can_frame_t *f)
{
    (void)ctx;
    (void)f;
}

static const uint32_t ids[] = {
    TANDEM_PROTO_SYNC_FRAME_ID,       TANDEM_PROTO_SYNC_END_FRAME_ID,   TANDEM_PROTO_DRIVE1_FB_FRAME_ID,
    TANDEM_PROTO_DRIVE2_FB_FRAME_ID,  TANDEM_PROTO_SENSORS_FRAME_ID,    TANDEM_PROTO_HOST_CMD_FRAME_ID,
    TANDEM_PROTO_UDS_REQUEST_FRAME_ID, TANDEM_PROTO_DRIVE_CMD_FRAME_ID, TANDEM_PROTO_HB_CTRL_FRAME_ID,
};

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static fw_app_t app;
    static const fw_hooks_t hooks = {drop, NULL, NULL, NULL};
    fw_app_init(&app, &hooks, NULL);
    for (size_t at = 0; at + 11 <= size; at += 11) {
        const uint8_t *r = data + at;
        hal_can_frame_t f;
        const size_t n_ids = sizeof ids / sizeof ids[0];
        f.id = r[0] < 2 * n_ids ? ids[r[0] % n_ids] : (uint32_t)(((r[0] << 3) | (r[1] >> 5)) & 0x7FFu);
        f.dlc = (uint8_t)((r[1] & 0x0Fu) > 8 ? 8 : (r[1] & 0x0Fu));
        memcpy(f.data, r + 2, 8);
        if (f.id == TANDEM_PROTO_HOST_CMD_FRAME_ID && (r[10] & 2u)) {
            f.dlc = 8;
            f.data[7] = 16; /* params.csv: ctl.host_node */
        }
        fw_app_on_frame(&app, &f);
        if (r[10] & 1u) {
            fw_app_tick(&app);
        }
    }
    return 0;
}
