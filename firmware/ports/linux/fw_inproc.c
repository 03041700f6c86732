/* The controller as a shared module the HIL loads for --bus inproc: frames go
 * straight from the HIL into fw_app_on_frame and back through a callback. */
#include <stdio.h>
#include <stdlib.h>

#include "fw_app.h" /* the node, whose contract with a port (port.h) this honours */
#include "fw_host.h"
#include "fw_params_file.h"

#define EXPORT __attribute__((visibility("default")))

EXPORT void *tandem_fw_create(const char *params_path, const uint8_t *key, uint32_t session, fw_send_cb send,
                              fw_trace_cb trace, void *ctx, char *err, size_t errlen)
{
    ctl_params_t p;
    ctl_params_defaults(&p);
    if (params_path && fw_params_load(params_path, &p, err, errlen) != 0) {
        return NULL;
    }
    fw_app_t *app = malloc(sizeof *app);
    if (!app) {
        snprintf(err, errlen, "out of memory");
        return NULL;
    }
    fw_hooks_t hooks = {.send = send, .trace = trace, .ctx = ctx, .key = key, .session = session};
    fw_app_init(app, &hooks, &p);
    return app;
}

EXPORT void tandem_fw_frame(void *fw, const hal_can_frame_t *f) { fw_app_on_frame(fw, f); }

EXPORT void tandem_fw_destroy(void *fw) { free(fw); }

/* replay: the currents the recording says were applied */
EXPORT void tandem_fw_set_applied(void *fw, int32_t ma1, int32_t ma2) { fw_app_set_applied(fw, ma1, ma2); }
