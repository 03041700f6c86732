/* lan9118.h - the SMSC LAN9118 Ethernet controller (the LAN9220 of the MPS2 boards, software compatible), in
 * its 32-bit mode: whole packets in and out through its FIFOs, no DMA. The processor-in-the-loop board
 * (an386_board.c) carries its CAN link on it, a cycle's frames in one packet. */
#ifndef LAN9118_H
#define LAN9118_H

#include <stdbool.h>
#include <stdint.h>

#define LAN9118_MTU 1514u /* an Ethernet frame without its CRC */

/* reset the controller at base, wait for it (bounded), set its MAC address and enable receive and transmit,
 * its interrupt line active high on a received packet (the caller enables the NVIC's); false when no
 * LAN9118 answers at base (its byte test reads otherwise) or it never comes ready */
bool lan9118_init(uint32_t base, const uint8_t mac[6]);
/* one frame (destination, source, type, payload; len at least 14, at most LAN9118_MTU) into the transmit
 * FIFO; false, and nothing written, when the FIFO has not room for it */
bool lan9118_send(uint32_t base, const uint8_t *frame, uint32_t len);
/* the next received frame into buf (its CRC left off): its length, 0 when none waits, -1 when one was
 * dropped (longer than cap, or received with an error; it is skipped whole) */
int32_t lan9118_recv(uint32_t base, uint8_t *buf, uint32_t cap);
/* the receive interrupt acknowledged: frames that come after it raise it again */
void lan9118_ack(uint32_t base);

#endif
