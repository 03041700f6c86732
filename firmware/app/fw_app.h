/* fw_app.h - the controller node: CAN frames in, CAN frames out. Portable: it
 * sees the bus only through the hooks, so the Linux host, the in-process HIL
 * and the MCU port run the same code. */
#ifndef FW_APP_H
#define FW_APP_H

#include "ctl_ctrl.h"
#include "ctl_request.h"
#include "fw_trace.h"
#include "hal_can.h"
#include "tandem_proto.h"

typedef struct {
    void (*send)(void *ctx, const hal_can_frame_t *f);
    void (*trace)(void *ctx, const fw_trace_t *t); /* may be NULL */
    void *ctx;
    /* hand the bus to the bootloader (a UDS programming session asked for in
     * IDLE); does not return when it does; NULL or false: there is none */
    bool (*enter_boot)(void *ctx);
} fw_hooks_t;

typedef struct {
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
    struct tandem_proto_host_cmd_t move_cmd; /* the move whose check is under way (st.job) */
} fw_app_t;

/* Start with the parameters given (schema defaults where p is NULL). */
void fw_app_init(fw_app_t *app, const fw_hooks_t *hooks, const ctl_params_t *p);

/* Replay support: take the currents the drives actually applied (mA) as the
 * command the observers integrate, instead of the node's own last output. */
void fw_app_set_applied(fw_app_t *app, int32_t ma1, int32_t ma2);

/* Handle one received frame; may send frames through the hooks. The cycle's
 * step runs once its input set (both drives, the sensors) is complete. */
void fw_app_on_frame(fw_app_t *app, const hal_can_frame_t *f);

/* A UDS_REQUEST frame (fw_diag.c); fw_app_on_frame passes them on. */
void fw_diag_on_frame(fw_app_t *app, const hal_can_frame_t *f);

/* The cycle's deadline (the port's timer, or the lock-step master's
 * SYNC_END): a cycle whose step has not run steps now with what came. */
void fw_app_tick(fw_app_t *app);

#endif
