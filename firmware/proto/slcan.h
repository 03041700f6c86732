/* slcan.h - SLCAN's classic data frame, as Lawicel's CANUSB protocol writes it and python-can's slcan
 * interface and Linux's slcand speak it: "tIIILDD..\r", 't', the 11-bit identifier in 3 hex digits, the length
 * in one, then each byte in two. The processor-in-the-loop link carries it both ways (the emulated board,
 * ports/cortexm/an386_board.c; the HIL, hil/qemu_link.cpp). */
#ifndef SLCAN_H
#define SLCAN_H

#include <stdbool.h>
#include <stdint.h>

#include "hal_can.h"

#define SLCAN_LINE_MAX 22u /* 't', 3 digits of identifier, the length, 16 of data, '\r' */

#ifdef __cplusplus
extern "C" {
#endif

/* f as a line into out (SLCAN_LINE_MAX characters of room; a length above 8 is sent as 8, an identifier
 * above 0x7FF as its low 11 bits, as a CAN controller's standard-id register takes it): its length, the '\r'
 * included */
uint32_t slcan_format(const hal_can_frame_t *f, char *out);
/* a line of len characters, its '\r' left off: true, and the frame in f, when it is a classic data frame whose
 * length matches its bytes (hex digits in either case) */
bool slcan_parse(const char *line, uint32_t len, hal_can_frame_t *f);
/* a hex digit's value (either case), or -1 */
int slcan_hexval(char c);

#ifdef __cplusplus
}
#endif

#endif
