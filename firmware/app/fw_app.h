/* fw_app.h - the controller node: CAN frames in, CAN frames out. Portable: it
 * sees the bus only through the hooks a port gives it, so the Linux host, the
 * in-process HIL and the MCU port run the same code. What a port provides and
 * calls is port.h; this is the node's state and what else it offers. */
#ifndef FW_APP_H
#define FW_APP_H

#include "ctl_ctrl.h"
#include "ctl_request.h"
#include "port.h"
#include "tandem_mac.h"

#define FW_CMD_WINDOW 4u

struct fw_app {
    fw_hooks_t hooks;
    ctl_params_t params;
    ctl_ctrl_config_t cfg;
    ctl_ctrl_state_t st;
    ctl_inputs_t in;
    uint8_t have;            /* bit0 drive1, bit1 drive2, bit2 sensors this cycle */
    bool stepped;            /* this cycle's step has run */
    bool synced;             /* at least one SYNC seen */
    uint8_t sync;
    ctl_mode_t hb_mode;      /* state and fault the last heartbeat reported */
    ctl_fault_t hb_fault;
    uint32_t unknown_ids, bad_dlcs;
    uint32_t foreign_cmds;   /* HOST_CMDs that did not carry ctl.host_node: refused */
    uint32_t repeated;       /* input frames not taken: a second one in a cycle, or one that answers another SYNC */
    uint32_t steps;
    uint16_t quiet_clocks;   /* fw_app_clock calls since the last SYNC (port.h) */
    struct tandem_proto_host_cmd_t move_cmd; /* the move whose check is under way (st.job) */
    /* the authenticated host traffic (tandem_mac.h, docs/protocol.md) */
    tandem_mac_key_t key;
    bool keyed;              /* a key was provisioned: host commands are taken with their MAC */
    uint32_t host_fresh;     /* the highest host freshness taken since start */
    uint32_t hb_fresh;       /* the heartbeats' counter */
    uint8_t hb_data[8], hb_len; /* the last heartbeat, whose MAC frame follows */
    bool hb_mac_due;
    /* the latest HOST_CMDs waiting for their HOST_CMD_MAC, oldest first: a MAC is checked against each, so
     * that a forged HOST_CMD sent between a host's command and its MAC does not cost the host its command */
    hal_can_frame_t cmd_frames[FW_CMD_WINDOW];
    uint8_t cmd_count;
    uint32_t reply_fresh;    /* the freshness of the command being answered */
    uint32_t move_fresh;     /* ... and of the move whose check is under way */
    uint32_t unauthenticated; /* HOST_CMDs not taken: no MAC, a wrong one, stale, or no key */
};

/* Replay support: take the currents the drives actually applied (mA) as the
 * command the observers integrate, instead of the node's own last output. */
void fw_app_set_applied(fw_app_t *app, int32_t ma1, int32_t ma2);

/* (fw_app_on_frame, port.h: the cycle's step runs once its input set, both
 * drives and the sensors, is complete; fw_app_tick: a cycle whose step has
 * not run steps now with what came.) */

/* A UDS_REQUEST frame (fw_diag.c); fw_app_on_frame passes them on. */
void fw_diag_on_frame(fw_app_t *app, const hal_can_frame_t *f);

#endif
