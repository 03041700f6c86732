/* fw_host.h - pieces the host builds of the controller share: loading a
 * parameter file, and the in-process entry the HIL opens with dlopen. */
#ifndef FW_HOST_H
#define FW_HOST_H

#include <stddef.h>
#include <stdint.h>

#include "fw_trace.h"
#include "hal_can.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef void (*fw_send_cb)(void *ctx, const hal_can_frame_t *f);
typedef void (*fw_trace_cb)(void *ctx, const fw_trace_t *t);

/* The entry points of tandem_fw_<numeric>.so (symbol names below). */
/* create: key (16 bytes, or NULL: none) and session as port.h's hooks take them */
typedef void *(*fw_create_fn)(const char *params_path, const uint8_t *key, uint32_t session, fw_send_cb send,
                              fw_trace_cb trace, void *ctx, char *err, size_t errlen);
typedef void (*fw_frame_fn)(void *fw, const hal_can_frame_t *f);
typedef void (*fw_destroy_fn)(void *fw);
typedef void (*fw_set_applied_fn)(void *fw, int32_t ma1, int32_t ma2);
#define FW_SET_APPLIED_SYMBOL "tandem_fw_set_applied"
#define FW_CREATE_SYMBOL "tandem_fw_create"
#define FW_FRAME_SYMBOL "tandem_fw_frame"
#define FW_DESTROY_SYMBOL "tandem_fw_destroy"

#ifdef __cplusplus
}
#endif

#endif
