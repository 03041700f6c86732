/* boot_g474.c - the bootloader on the STM32G474 (firmware/boot,
 * docs/bootloader.md), at 0x08000000. At reset: the watchdog started; unless
 * the application asked for it (the word in .noinit) or its last starts
 * never came up (boot_tries) it starts a checked application; otherwise it
 * serves UDS on FDCAN1 (UDS_REQUEST only), kicking the watchdog, until a
 * reset is asked for. */
#include <stdint.h>

#include "board.h"
#include "boot.h"
#include "g474_layout.h"
#include "g474_silicon.h"
#include "stm32g4.h"
#include "tandem_proto.h"

extern const boot_flash_t g474_flash;

/* the application's request to stay (its main.c writes it before its reset) */
__attribute__((section(".noinit"))) volatile uint32_t boot_request;
/* the application's session word (main.c), at the same place after boot_request: reserved here too, so
 * that the bootloader's start does not overwrite it and the session steps on at every reset */
__attribute__((section(".noinit.session"))) volatile uint32_t session_word;
/* the image's starts that never came up (boot.h: boot_try_start; main.c clears it) */
__attribute__((section(".noinit.tries"))) volatile uint32_t boot_tries;

static boot_t b;

static void send(void *ctx, const hal_can_frame_t *f)
{
    (void)ctx;
    (void)board_can_send(f);
}

static void on_frame(const hal_can_frame_t *f) { boot_on_frame(&b, f); }

/* into the application: its vector table, its stack, its reset handler; interrupts masked (the node's
 * reset handler unmasks them once its own vector table is in place). The watchdog runs on: an image that
 * hangs before it starts its own is reset, and counted (boot_tries) */
static void start_application(void)
{
    const uint32_t *v = (const uint32_t *)BOOT_G474_APP_START;
    SYST_CSR = 0;
    SCB_VTOR = BOOT_G474_APP_START;
    __asm volatile("cpsid i\n\tdsb\n\tisb\n\tmsr msp, %0\n\tbx %1" : : "r"(v[0]), "r"(v[1]) : "memory");
}

int main(void)
{
    /* the watchdog first: nothing before it may hang the board for good (a read of a torn descriptor
     * raises the NMI, g474_board.c; a fault resets) */
    board_watchdog_start(G474_BOOT_WATCHDOG_MS);
    const uint32_t ids[] = {TANDEM_PROTO_UDS_REQUEST_FRAME_ID};
    const bool asked = boot_request == BOOT_REQUEST_MAGIC;
    const bool power_on = (RCC_CSR & RCC_CSR_BORRSTF) != 0u;
    RCC_CSR |= RCC_CSR_RMVF; /* the reset's cause read: cleared for the next */
    boot_request = 0;
    boot_desc_t d;
    /* boot_app_check reads through g474_flash, which refuses a part other than the layout's 512 KiB:
     * there, no image is found and the bootloader stays */
    if (!asked && boot_app_check(&g474_flash, &d) == BOOT_APP_VALID && boot_try_start(&boot_tries, power_on)) {
        start_application();
    }
    boot_tries = BOOT_TRIES_MAGIC; /* in charge: after the next reset (a new image's) three starts again */
    board_init(ids, 1, false); /* polled: the bootloader has no CAN interrupt handler */
    boot_init(&b, &g474_flash, send, 0, asked);
    for (;;) {
        board_can_poll(on_frame); /* polled: the bootloader has nothing else to do */
        board_watchdog_kick();
        if (b.reset_requested) {
            for (volatile uint32_t i = 0; i < 200000u; ++i) {
                board_can_poll(on_frame); /* let the reset's answer go out (70 to 120 ms) */
                board_watchdog_kick();
            }
            board_reset();
        }
    }
}
