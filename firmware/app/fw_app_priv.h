/* fw_app_priv.h - what the node's files share (fw_app.c, fw_host_cmd.c). */
#ifndef FW_APP_PRIV_H
#define FW_APP_PRIV_H

#include "fw_app.h"

/* one frame out through the send hook */
void fw_app_send(fw_app_t *app, uint32_t id, const uint8_t *data, int len);
/* the configuration again from the parameters */
void fw_app_reconfigure(fw_app_t *app);
/* the MAC frame (id mac_id) of a frame id data[0..len) sent, where the node is keyed (tandem_mac.h) */
void fw_app_send_mac(fw_app_t *app, const uint8_t *data, int len, uint32_t id, uint32_t mac_id, uint32_t fresh);
/* a frame out, and after it its MAC frame (id mac_id) where the node is keyed (tandem_mac.h) */
void fw_app_send_authenticated(fw_app_t *app, uint32_t id, const uint8_t *data, int len, uint32_t mac_id,
                               uint32_t fresh);
/* a HOST_CMD_MAC: the waiting HOST_CMD taken (fw_app_host_cmd) if its MAC and freshness check, else refused */
void fw_app_host_auth(fw_app_t *app, const hal_can_frame_t *f);
/* a HOST_CMD, answered on HOST_REPLY (a move once its check is through) */
void fw_app_host_cmd(fw_app_t *app, const struct tandem_proto_host_cmd_t *c);
/* a slice of the requested move's grasp check, before the cycle's step */
void fw_app_check_move(fw_app_t *app);

#endif
