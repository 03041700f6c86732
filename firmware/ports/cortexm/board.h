/* board.h - what the Cortex-M ports (main.c: the controller node,
 * boot_g474.c: the bootloader) need of a board. g474_board.c is the
 * STM32G474's; an386_board.c QEMU's mps2-an386, its bus an SLCAN link on a
 * UART (the processor-in-the-loop runs); generic_board.c stands in where there
 * is no board (the Cortex-M0+ image of the no-FPU proof): a clock, no bus. */
#ifndef BOARD_H
#define BOARD_H

#include <stdbool.h>
#include <stdint.h>

#include "hal_can.h"

/* the core clock (170 MHz on the G474, from the PLL) and the CAN bus at
 * 1 Mbit/s, classic frames, its filters passing only `ids`; with irq its
 * receive, transmit-complete and bus-off events interrupt (the node), else
 * the caller polls (the bootloader: no handler there) */
void board_init(const uint32_t *ids, uint32_t n_ids, bool irq);
uint32_t board_core_hz(void);
/* whether the SysTick is the cycle's deadline (a board on its own clock: always), or the bus gives it (the
 * lock-step HIL's SYNC_END: the emulated board in a lock-step run, an386_board.c) */
bool board_tick_is_deadline(void);
/* the interrupt priority frames and the tick share (they must not preempt
 * each other: port.h) */
#define BOARD_NODE_PRIORITY 0x80u
/* take the frames that came; each goes to rx; send what waits; after a
 * bus-off, rejoin the bus. Called from the CAN interrupt (or polled) */
void board_can_poll(void (*rx)(const hal_can_frame_t *f));
/* queue a frame; false when the queue is full (the frame is dropped and
 * counted: a send must not block) */
bool board_can_send(const hal_can_frame_t *f);
uint32_t board_can_dropped(void);
uint32_t board_can_bus_offs(void);
/* the independent watchdog: started once (a reset after timeout_ms without
 * a kick), then kicked from the tick */
void board_watchdog_start(uint32_t timeout_ms);
void board_watchdog_kick(void);
/* the bus key the bootloader holds in its slot (firmware/boot/boot_key.c); false where none was
 * provisioned (the node then takes no host command: port.h) */
bool board_bus_key(uint8_t key[16]);
/* a system reset (does not return) */
void board_reset(void);
/* the STM32G474's flash read, memory-mapped: 0, or -1 where a double word failed its ECC (the NMI
 * counted it: g474_board.c) */
int g474_flash_read(uint32_t addr, uint8_t *d, uint32_t n);

#endif
