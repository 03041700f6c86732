/* fw_app_priv.h - what the node's files share (fw_app.c, fw_host_cmd.c). */
#ifndef FW_APP_PRIV_H
#define FW_APP_PRIV_H

#include "fw_app.h"

/* one frame out through the send hook */
void fw_app_send(fw_app_t *app, uint32_t id, const uint8_t *data, int len);
/* the configuration again from the parameters */
void fw_app_reconfigure(fw_app_t *app);
/* a HOST_CMD, answered on HOST_REPLY (a move once its check is through) */
void fw_app_host_cmd(fw_app_t *app, const struct tandem_proto_host_cmd_t *c);
/* a slice of the requested move's grasp check, before the cycle's step */
void fw_app_check_move(fw_app_t *app);

#endif
