/* port.h - the contract between the controller node (fw_app) and a port, as
 * declarations in both directions (the tinyusb dcd.h habit): what a port
 * provides, what it calls, and from which context. The ports: the Linux
 * process (ports/linux/fw_main.c), the HIL's in-process module
 * (ports/linux/fw_inproc.c), the Cortex-M image (ports/cortexm/main.c), and
 * the target replay's two ends (fw_replay.h: ports/linux/fw_replay_main.c on
 * the host, ports/cortexm/replay_an386.c on QEMU's emulated Cortex-M4).
 *
 * One context: fw_app_on_frame and fw_app_tick may both run the cycle's
 * control step (the one that completes the cycle's inputs, or the tick if
 * inputs are missing) and a host request's plan check, so they must not
 * preempt each other: a port calls them from one context (one thread, or
 * interrupts of one priority), and the hooks below are called back from
 * it. The step runs to completion inside that call. Work that spans periods
 * is cut into slices that ride on the steps: a move's grasp check checks
 * CTL_CHECK_POINTS_PER_CYCLE instants of its plan before each step and is
 * answered when through (whole, it was 0.33 M instructions in float and
 * 1.9 M in fixed point on the emulated Cortex-M4, 3 and 17 ms at 170 MHz;
 * sliced, a step with its slice stays under half a period: BENCHMARKS.md).
 * A GRASP request's gain check and a parameter write's reconfiguration run
 * whole, about 10-20 k instructions. */
#ifndef PORT_H
#define PORT_H

#include <stdbool.h>
#include <stdint.h>

#include "ctl_params.h"
#include "fw_trace.h"
#include "hal_can.h"
#include "tandem_proto.h"

/* ---- What a port provides: the node's hooks, called from the one context ---- */
typedef struct {
    /* queue a frame for transmission; must not block (a full queue drops and counts it) */
    void (*send)(void *ctx, const hal_can_frame_t *f);
    /* optional (NULL on a board): the host build's debug trace, one per step */
    void (*trace)(void *ctx, const fw_trace_t *t);
    void *ctx;
    /* optional (NULL, or false returned: there is none): hand the bus to the
     * bootloader, asked for by a UDS programming session in IDLE (fw_diag.c);
     * does not return when it does (a board resets, the Linux port execs
     * tandem_boot) */
    bool (*enter_boot)(void *ctx);
    /* the bus key (tandem_mac.h; docs/protocol.md "Authenticated host traffic"): NULL where none was
     * provisioned, and then the node takes no host command (NO_KEY) and sends its heartbeat and replies
     * without their MAC. Copied at fw_app_init; a port keeps it out of every log. */
    const uint8_t *key;
    /* the node's session, a number the port draws at every start (31 bits; a random source where the
     * port has one, the HIL's seed in a lock-step run): every MAC covers it, so that no frame recorded
     * before a restart is taken after it */
    uint32_t session;
} fw_hooks_t;

/* The tick: every FW_PERIOD_US (the DBC's SYNC cycle time) the port calls
 * fw_app_tick at the cycle's deadline. The Cortex-M port ticks from its own
 * timer (SysTick at 1 / FW_PERIOD_US) and kicks its watchdog there: a node
 * that stops ticking resets. The Linux ports have no timer of their own:
 * their deadline is the bus's, the lock-step master's SYNC_END (or the next
 * SYNC), so a node on a host runs at the pace of the HIL that drives it. */
#define FW_PERIOD_US (TANDEM_PROTO_SYNC_CYCLE_TIME_MS * 1000u)
#define FW_TICK_HZ (1000000u / FW_PERIOD_US)

/* ---- What the port calls: the node (fw_app.c), from the one context ---- */
typedef struct fw_app fw_app_t; /* the node's state (fw_app.h); a port owns one */

/* Once, before any frame: the hooks, and the parameters (the schema's defaults where p is NULL). */
void fw_app_init(fw_app_t *app, const fw_hooks_t *hooks, const ctl_params_t *p);

/* For every received classic CAN frame (the port's filters may pass only the node's ids). */
void fw_app_on_frame(fw_app_t *app, const hal_can_frame_t *f);

/* At the cycle's deadline (above). */
void fw_app_tick(fw_app_t *app);

/* The node's own clock, every FW_HB_CLOCK_MS (the DBC's HB_CTRL cycle time), from the one context: a bus
 * with no SYNC master steps no cycle, so the heartbeat, which rides on the steps, would stop; once no SYNC has
 * come for FW_HB_QUIET_MS the node sends it on this clock instead (as a CANopen heartbeat producer does on its
 * own timer), so that a host finds an idle node and reads its mode on a bus nobody drives. A bus with its
 * SYNC master (a lock-step HIL waits at most a second for a command) never sees one of these. */
#define FW_HB_CLOCK_MS TANDEM_PROTO_HB_CTRL_CYCLE_TIME_MS
#define FW_HB_QUIET_MS 1500u
void fw_app_clock(fw_app_t *app);

#endif
