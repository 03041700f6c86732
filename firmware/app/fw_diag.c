/* fw_diag.c - the controller node's part of UDS (ISO 14229) on UDS_REQUEST:
 * single frames only; what it needs is to hand the bus to the bootloader.
 *   10 01      default session: 50 01
 *   10 02      programming session: only in IDLE (nothing held, nothing
 *              moving; else 7F 10 22 conditionsNotCorrect and nothing
 *              changes), then the port's enter_boot hook: the bootloader
 *              takes over and answers (the hook does not return), or there
 *              is none behind this port (7F 10 22)
 *   3E 00      tester present: 7E 00
 *   22 F1 81   applicationSoftwareIdentification: "CTL" and the numeric build
 *              ('F' float, 'X' fixed): how a tester tells the node from its
 *              bootloader (which answers 22 F1 80 and refuses F1 81)
 *   22 F1 A1   the parameter schema this node was built with: CTL_PARAM_SCHEMA_HASH
 *              (4 bytes, big-endian; gen_params.py schema_hash), so that a host
 *              with another params.csv refuses to write values whose indices
 *              mean other things here
 *   22 other   7F 22 31 requestOutOfRange (ISO 14229-1: a DID not supported)
 *   anything else: 7F SID 11 (serviceNotSupported); multi-frame requests are
 *   not taken (the bootloader's services need the programming session). */
#include "fw_app.h"
#include "tandem_proto.h"

static void respond(fw_app_t *app, const uint8_t *d, uint8_t n)
{
    hal_can_frame_t f = {.id = TANDEM_PROTO_UDS_RESPONSE_FRAME_ID, .dlc = (uint8_t)(n + 1u)};
    f.data[0] = n;
    for (uint8_t i = 0; i < n; ++i) {
        f.data[1u + i] = d[i];
    }
    app->hooks.send(app->hooks.ctx, &f);
}

void fw_diag_on_frame(fw_app_t *app, const hal_can_frame_t *f)
{
    const uint8_t n = f->dlc ? f->data[0] : 0;
    if (f->dlc < 2 || (n >> 4) != 0 || n < 1 || n + 1u > f->dlc) {
        return; /* not a single frame */
    }
    const uint8_t sid = f->data[1], sub = n > 1 ? (uint8_t)(f->data[2] & 0x7Fu) : 0;
    /* suppressPosRspMsgIndicationBit (ISO 14229-1): a positive answer is not sent (3E 80, the usual
     * keep-alive; 10 81); a negative one still is */
    const bool quiet = n > 1 && (f->data[2] & 0x80u);
    const uint8_t refused[3] = {0x7F, sid, 0x22}, unsupported[3] = {0x7F, sid, 0x11};
    if (sid == 0x10 && n == 2 && sub == 1) {
        const uint8_t r[6] = {0x50, 0x01, 0x00, 0x32, 0x01, 0xF4};
        if (!quiet) {
            respond(app, r, 6);
        }
    } else if (sid == 0x10 && n == 2 && sub == 2) {
        if (app->st.mode != CTL_MODE_IDLE || !app->hooks.enter_boot || !app->hooks.enter_boot(app->hooks.ctx)) {
            respond(app, refused, 3);
        }
    } else if (sid == 0x22 && n == 3 && f->data[2] == 0xF1 && f->data[3] == 0x81) {
        const uint8_t r[7] = {0x62, 0xF1, 0x81, 'C', 'T', 'L', CTL_FIXED ? 'X' : 'F'};
        respond(app, r, 7);
    } else if (sid == 0x22 && n == 3 && f->data[2] == 0xF1 && f->data[3] == 0xA1) {
        const uint32_t h = CTL_PARAM_SCHEMA_HASH;
        const uint8_t r[7] = {0x62, 0xF1, 0xA1, (uint8_t)(h >> 24), (uint8_t)(h >> 16), (uint8_t)(h >> 8), (uint8_t)h};
        respond(app, r, 7);
    } else if (sid == 0x22 && n == 3) {
        const uint8_t out_of_range[3] = {0x7F, 0x22, 0x31};
        respond(app, out_of_range, 3);
    } else if (sid == 0x3E && n == 2 && sub == 0) {
        const uint8_t r[2] = {0x7E, 0x00};
        if (!quiet) {
            respond(app, r, 2);
        }
    } else {
        respond(app, unsupported, 3);
    }
}
