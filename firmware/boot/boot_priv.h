/* boot_priv.h - what the bootloader's files share (boot_uds.c, boot_security.c, boot_image.c, boot_key.c). */
#ifndef BOOT_PRIV_H
#define BOOT_PRIV_H

#include "boot.h"

enum { /* negative response codes */
    NRC_SERVICE = 0x11, NRC_SUBFUNCTION = 0x12, NRC_LENGTH = 0x13, NRC_CONDITIONS = 0x22, NRC_SEQUENCE = 0x24,
    NRC_RANGE = 0x31, NRC_SECURITY = 0x33, NRC_INVALID_KEY = 0x35, NRC_ATTEMPTS = 0x36, NRC_NOT_ACCEPTED = 0x70,
    NRC_SUSPENDED = 0x71,
    NRC_PROGRAMMING = 0x72, NRC_COUNTER = 0x73, NRC_PENDING = 0x78, NRC_SESSION = 0x7F,
};
enum { DID_BUS_KEY = 0xF1A0 };

/* the board's watchdog kicked (boot_flash_t.kick), where it has one */
static inline void boot_kick(const boot_flash_t *fl)
{
    if (fl->kick) {
        fl->kick(fl->ctx);
    }
}

/* CRC-32 of the size bytes at addr as the flash reads them back, the watchdog kicked between chunks;
 * 0, or -1 when a read fails (an ECC error on the STM32G474) */
int boot_crc_of(const boot_flash_t *fl, uint32_t addr, uint32_t size, uint32_t *crc);

/* a response of up to 7 bytes: one ISO-TP single frame */
void boot_respond(boot_t *b, const uint8_t *d, uint32_t n);
/* a negative response: 7F sid nrc */
void boot_refuse(boot_t *b, uint8_t sid, uint8_t nrc);
/* whether the programming services may run: no key held, or SecurityAccess passed (boot_security.c) */
bool boot_may_program(boot_t *b);
/* 27 01/02 and 2E F1A0 (boot_security.c) */
void boot_security_access(boot_t *b, const uint8_t *d, uint32_t n);
void boot_write_key(boot_t *b, const uint8_t *d, uint32_t n);

#endif
