/* image_header.h - what a Tandem Cortex-M image says of itself: 16 bytes the
 * build writes right after the vector table (ports/cortexm/startup.c), found
 * through the vector table's entry 7, which both Armv7-M and Armv6-M reserve
 * (the core never reads entries 7 to 10). The bootloader commits and boots
 * an image only where its header names this board and the address the image
 * was linked for (boot_image.c); ./tandem flash reads the same bytes before
 * it sends anything (docs/bootloader.md "What the bootloader checks").
 *
 *   word 0  TANDEM_IMAGE_MAGIC ("TNDM" in memory)
 *   word 1  the board: TANDEM_BOARD_G474, _AN386 or _M0PLUS (four ASCII bytes)
 *   word 2  the link address: where the vector table was linked
 *   word 3  the header's version (1)
 * All little-endian, as the core reads them. */
#ifndef TANDEM_IMAGE_HEADER_H
#define TANDEM_IMAGE_HEADER_H

#include <stdint.h>

#define TANDEM_IMAGE_MAGIC 0x4D444E54u /* 'T' 'N' 'D' 'M' */
#define TANDEM_IMAGE_VERSION 1u
#define TANDEM_IMAGE_HEADER_VECTOR 7 /* the vector table's entry that holds the header's address */
#define TANDEM_BOARD_G474 0x34373447u   /* "G474": the STM32G474 board, behind its bootloader */
#define TANDEM_BOARD_AN386 0x36383341u  /* "A386": QEMU's mps2-an386 (the target replay) */
#define TANDEM_BOARD_M0PLUS 0x2B50304Du /* "M0P+": the Cortex-M0+ build */

typedef struct {
    uint32_t magic, board, link, version;
} tandem_image_header_t;

#endif
