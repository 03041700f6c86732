/* main.c - the controller node on a Cortex-M (port.h's contract): the node
 * (fw_app) on the board's CAN bus (board.h) and its SysTick at the DBC's
 * period (FW_TICK_HZ, 1 kHz). Frames
 * come from the CAN receive interrupt, the tick from SysTick, both at one
 * priority so that neither preempts the other; frames out go to the CAN
 * driver's queue; the tick kicks the watchdog. A UDS programming session
 * asked for in IDLE leaves the bootloader a word in .noinit and resets. */
#include <stdint.h>

#include "board.h"
#include "boot.h"
#include "fw_app.h" /* the node, whose contract with a port (port.h) this honours */
#include "cortexm_core.h"

#define WATCHDOG_MS 20u /* twenty periods without a tick: the node hangs, the board resets */

static fw_app_t app;

/* kept over a reset: the bootloader reads it (boot.h) */
__attribute__((section(".noinit"))) volatile uint32_t boot_request;
/* the session's seed over resets (main); the bootloader reserves the same word (boot_g474.c) */
__attribute__((section(".noinit.session"))) volatile uint32_t session_word;
/* the bootloader's count of starts that never came up (boot.h): cleared once the node has run a second */
__attribute__((section(".noinit.tries"))) volatile uint32_t boot_tries;
static uint32_t ticks;

static void queue_frame(void *ctx, const hal_can_frame_t *f)
{
    (void)ctx;
    (void)board_can_send(f); /* a full queue drops the frame and counts it (board_can_dropped) */
}

static bool enter_boot(void *ctx)
{
    (void)ctx;
    boot_request = BOOT_REQUEST_MAGIC;
    board_reset();
    return false;
}

static void on_frame(const hal_can_frame_t *f) { fw_app_on_frame(&app, f); }

void FDCAN1_IT0_IRQHandler(void) { board_can_poll(on_frame); }

void SysTick_Handler(void)
{
    if (board_tick_is_deadline()) {
        fw_app_tick(&app);
    }
    static uint32_t clock_ticks;
    if (++clock_ticks == FW_HB_CLOCK_MS * FW_TICK_HZ / 1000u) {
        clock_ticks = 0;
        fw_app_clock(&app); /* the heartbeat where no SYNC comes (port.h) */
    }
    board_watchdog_kick();
    if (ticks < FW_TICK_HZ && ++ticks == FW_TICK_HZ) {
        boot_tries = 0; /* up for a second: this image starts */
    }
}

int main(void)
{
    /* the frames the node takes (tandem.dbc); the hardware filters the rest */
    static const uint32_t ids[] = {TANDEM_PROTO_SYNC_FRAME_ID,        TANDEM_PROTO_SYNC_END_FRAME_ID,
                                   TANDEM_PROTO_DRIVE1_FB_FRAME_ID,   TANDEM_PROTO_DRIVE2_FB_FRAME_ID,
                                   TANDEM_PROTO_SENSORS_FRAME_ID,     TANDEM_PROTO_HOST_CMD_FRAME_ID,
                                   TANDEM_PROTO_HOST_CMD_MAC_FRAME_ID, TANDEM_PROTO_UDS_REQUEST_FRAME_ID};
    /* the bus key from the bootloader's slot, and a session that differs from start to start: a word kept over
     * resets (.noinit), stepped at each start, whose first value is what the RAM powered up with. A weak
     * source against a power cycle (docs/protocol.md says so) until the board's RNG is brought up */
    static uint8_t key[16];
    const bool keyed = board_bus_key(key);
    session_word = session_word * 1664525u + 1013904223u;
    const fw_hooks_t hooks = {queue_frame, 0, 0, enter_boot, keyed ? key : 0, session_word};
    /* the bus first, so that the node's boot-up heartbeat goes out on it (before, it went into a controller
     * not yet initialised, and was lost); no frame is taken before the node is (interrupts masked) */
    __asm volatile("cpsid i");
    board_init(ids, sizeof ids / sizeof ids[0], true);
    fw_app_init(&app, &hooks, 0);
    for (unsigned i = 0; i < sizeof key; ++i) {
        key[i] = 0; /* the node holds its expanded copy */
    }
    /* the tick and the watchdog running before the first frame is taken: a cycle taken with no tick behind
     * it has no deadline (on QEMU, with the tick set up after the unmasking, the frames' interrupts ran
     * first and the SysTick started as late as the 8th cycle of a lock-step run) */
    board_watchdog_start(WATCHDOG_MS);
    SCB_SHPR3 = (SCB_SHPR3 & 0x00FFFFFFu) | (BOARD_NODE_PRIORITY << 24); /* SysTick at the CAN interrupt's priority */
    SYST_RVR = board_core_hz() / FW_TICK_HZ - 1u;
    SYST_CVR = 0;
    SYST_CSR = 7u; /* core clock, interrupt, enable */
    __asm volatile("cpsie i");
    for (;;) {
        __asm volatile("wfi");
    }
}
