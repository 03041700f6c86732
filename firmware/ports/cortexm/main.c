/* main.c - the controller node on a Cortex-M: the node (fw_app) on the core's
 * SysTick at the control rate. What exists: startup, the 1 kHz tick that
 * closes a cycle whose inputs did not all come (fw_app_tick), and the node's
 * parameters at the schema's defaults. What does not exist yet: the FDCAN
 * driver (frames in: fw_app_on_frame from its receive interrupt; frames out:
 * the send hook into its transmit FIFO), the flash driver and the watchdog.
 * Until then frames to send wait in a small queue nobody drains. */
#include <stdint.h>

#include "port.h"  /* the contract this port honours */

#define CORE_CLOCK_HZ 16000000u /* the reset clock (HSI16); the PLL to 170 MHz comes with the clock driver */
#define TICK_HZ 1000u

/* SysTick: the Cortex-M core's own timer (ARMv6-M/ARMv7-M system control space) */
#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)

/* AIRCR: the core's reset request (ARMv6-M/ARMv7-M system control block) */
#define SCB_AIRCR (*(volatile uint32_t *)0xE000ED0Cu)
#define BOOT_REQUEST_MAGIC 0xB007B007u

static fw_app_t app;

/* kept over a reset (.noinit): what the bootloader reads to stay and answer the
 * programming session this node was asked for */
__attribute__((section(".noinit"))) volatile uint32_t boot_request;

static bool enter_boot(void *ctx)
{
    (void)ctx;
    boot_request = BOOT_REQUEST_MAGIC;
    __asm volatile("dsb");
    SCB_AIRCR = 0x05FA0004u; /* VECTKEY, SYSRESETREQ */
    for (;;) {
        __asm volatile("" ::: "memory"); /* the reset comes */
    }
    return false;
}
static hal_can_frame_t tx_queue[16];
static volatile uint32_t tx_count, ticks;

static void queue_frame(void *ctx, const hal_can_frame_t *f)
{
    (void)ctx;
    tx_queue[tx_count % 16u] = *f;
    ++tx_count;
}

/* what the FDCAN receive interrupt will call for each frame; reached through a
 * volatile pointer so that the image holds the whole node, its frame decoding
 * included, before that driver exists */
static void on_frame(const hal_can_frame_t *f) { fw_app_on_frame(&app, f); }
void (*volatile can_rx)(const hal_can_frame_t *f);

uint32_t hal_time_us(void) { return ticks * (1000000u / TICK_HZ); }

void SysTick_Handler(void)
{
    ++ticks;
    fw_app_tick(&app);
}

int main(void)
{
    const fw_hooks_t hooks = {queue_frame, 0, 0, enter_boot};
    fw_app_init(&app, &hooks, 0);
    can_rx = on_frame;
    SYST_RVR = CORE_CLOCK_HZ / TICK_HZ - 1u;
    SYST_CVR = 0;
    SYST_CSR = 7u; /* core clock, interrupt, enable */
    for (;;) {
        __asm volatile("wfi");
    }
}
