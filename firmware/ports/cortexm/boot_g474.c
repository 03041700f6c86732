/* boot_g474.c - the bootloader on the STM32G474 (firmware/boot,
 * docs/bootloader.md), at 0x08000000. At reset: unless the application asked
 * for it (the word in .noinit) it starts a checked application; otherwise it
 * serves UDS on FDCAN1 (UDS_REQUEST only), kicking the watchdog, until a
 * reset is asked for. */
#include <stdint.h>

#include "board.h"
#include "boot.h"
#include "g474_layout.h"
#include "stm32g4.h"
#include "tandem_proto.h"

extern const boot_flash_t g474_flash;

/* the application's request to stay (its main.c writes it before its reset) */
__attribute__((section(".noinit"))) volatile uint32_t boot_request;
/* the application's session word (main.c), at the same place after boot_request: reserved here too, so
 * that the bootloader's start does not overwrite it and the session steps on at every reset */
__attribute__((section(".noinit.session"))) volatile uint32_t session_word;

static boot_t b;

static void send(void *ctx, const hal_can_frame_t *f)
{
    (void)ctx;
    (void)board_can_send(f);
}

static void on_frame(const hal_can_frame_t *f) { boot_on_frame(&b, f); }

/* into the application: its vector table, its stack, its reset handler */
static void start_application(void)
{
    const uint32_t *v = (const uint32_t *)BOOT_G474_APP_START;
    SYST_CSR = 0;
    SCB_VTOR = BOOT_G474_APP_START;
    __asm volatile("dsb\n\tisb\n\tmsr msp, %0\n\tbx %1" : : "r"(v[0]), "r"(v[1]) : "memory");
}

int main(void)
{
    const uint32_t ids[] = {TANDEM_PROTO_UDS_REQUEST_FRAME_ID};
    const bool asked = boot_request == BOOT_REQUEST_MAGIC;
    boot_request = 0;
    boot_desc_t d;
    if (!asked && boot_app_check(&g474_flash, &d) == BOOT_APP_VALID) {
        start_application();
    }
    board_init(ids, 1, false); /* polled: the bootloader has no CAN interrupt handler */
    board_watchdog_start(500);
    boot_init(&b, &g474_flash, send, 0, asked);
    for (;;) {
        board_can_poll(on_frame); /* polled: the bootloader has nothing else to do */
        board_watchdog_kick();
        if (b.reset_requested) {
            for (volatile uint32_t i = 0; i < 200000u; ++i) {
                board_can_poll(on_frame); /* let the reset's answer go out */
            }
            board_reset();
        }
    }
}
