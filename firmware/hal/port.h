/* port.h - the contract between the controller node (fw_app) and a port:
 * the Linux process (ports/linux/fw_main.c), the HIL's in-process module
 * (ports/linux/fw_inproc.c), the Cortex-M image (ports/cortexm/main.c), and
 * the target replay's two ends (fw_replay.h: ports/linux/fw_replay_main.c on
 * the host, ports/cortexm/replay_an386.c on QEMU's emulated Cortex-M4).
 *
 * The port calls (fw_app.h):
 *   fw_app_init(app, hooks, params)  once, before any frame;
 *   fw_app_on_frame(app, frame)      for every received classic CAN frame;
 *   fw_app_tick(app)                 at the cycle's deadline (the port's 1 kHz
 *                                    timer, or the lock-step master's SYNC_END).
 * Both of the last two may run the cycle's control step (the one that
 * completes the cycle's inputs, or the tick if inputs are missing), and a
 * host request's plan check, so they must not preempt each other: a port
 * calls them from one context (one thread, or interrupts of one priority).
 * The step runs to completion inside that call. Work that spans periods is
 * cut into slices that ride on the steps: a move's grasp check checks 16
 * instants of its plan before each step (CTL_CHECK_POINTS_PER_CYCLE) and is
 * answered when through. Whole, it was 0.33 M instructions (float) and 1.9 M
 * (fixed) on the emulated Cortex-M4, 3 and 17 ms at 170 MHz; sliced, a step
 * with its slice stays under half a period (BENCHMARKS.md). A GRASP
 * request's gain check and a parameter write's reconfiguration run whole:
 * after the fixed-point division was made fast they cost about 10-20 k
 * instructions, a fraction of a period.
 *
 * The port provides:
 *   hooks.send(ctx, frame)           queue a frame for transmission; called
 *                                    from the context above, must not block;
 *   hooks.trace(ctx, trace)          optional host-only debug trace (NULL on a board);
 *   hooks.enter_boot(ctx)            optional: hand the bus to the bootloader (a UDS
 *                                    programming session in IDLE, fw_diag.c); does
 *                                    not return when it does (a board resets, the
 *                                    Linux port execs tandem_boot);
 *   hal_time_us()                    microseconds since boot (hal_can.h), wrapping.
 * A watchdog kick belongs to the port's tick (the Cortex-M port kicks the
 * G474's independent watchdog from SysTick: a node that stops ticking resets). */
#ifndef PORT_H
#define PORT_H

#include "fw_app.h"
#include "hal_can.h"

#endif
