/* generic_board.c - board.h where there is no board (the Cortex-M0+ image
 * of the no-FPU proof): the reset clock, no bus (frames to send wait in a
 * queue nobody drains), no watchdog. */
#include "board.h"

static uint32_t dropped;

void board_init(const uint32_t *ids, uint32_t n_ids, bool irq)
{
    (void)ids;
    (void)n_ids;
    (void)irq;
}

bool board_tick_is_deadline(void) { return true; }

uint32_t board_core_hz(void) { return 16000000u; }

void board_can_poll(void (*rx)(const hal_can_frame_t *f)) { (void)rx; }

bool board_can_send(const hal_can_frame_t *f)
{
    (void)f;
    ++dropped;
    return false;
}

uint32_t board_can_dropped(void) { return dropped; }

uint32_t board_can_bus_offs(void) { return 0; }

void board_watchdog_start(uint32_t timeout_ms) { (void)timeout_ms; }

void board_watchdog_kick(void) {}

void board_reset(void)
{
    *(volatile uint32_t *)0xE000ED0Cu = 0x05FA0004u;
    for (;;) {
    }
}

bool board_bus_key(uint8_t key[16])
{
    (void)key;
    return false; /* no key store: the image proves size and speed, it commands nothing */
}
