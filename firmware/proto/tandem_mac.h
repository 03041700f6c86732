/* tandem_mac.h - the MAC that authenticates Tandem's host traffic on CAN, the
 * way AUTOSAR SecOC does it: AES-128-CMAC (NIST SP 800-38B, RFC 4493) over the
 * frame and two freshness words, truncated to 32 bits and carried in a
 * companion frame (HOST_CMD_MAC, HOST_REPLY_MAC, HB_CTRL_MAC of tandem.dbc).
 * What it covers and what it protects against: docs/protocol.md
 * "Authenticated host traffic".
 *
 * The authenticated message of a frame, 11 to 19 bytes:
 *   id (2 bytes, big-endian), dlc (1), data (dlc bytes), a (4, big-endian), b (4, big-endian)
 * where a is the controller's session (a number it draws at start) and b the
 * frame's freshness (the host's counter for HOST_CMD and the reply that
 * answers it, the controller's heartbeat counter for HB_CTRL). The truncated
 * MAC is the CMAC's first four bytes, big-endian.
 *
 * Integer-only, no allocation: it runs in both numeric builds and on the
 * Cortex-M. The rounds use a 1 KiB table (S-box and MixColumns together);
 * built with TANDEM_MAC_SMALL (the Cortex-M0+ image, short of flash) they use
 * the 256-byte S-box alone and compute MixColumns, about twice the time.
 * Not constant-time (the tables are lookups): on a controller whose caches an
 * attacker cannot time, as here. */
#ifndef TANDEM_MAC_H
#define TANDEM_MAC_H

#include <stdbool.h>
#include <stdint.h>

#define TANDEM_MAC_KEY_LEN 16u

typedef struct {
    uint8_t round[176]; /* the AES-128 key schedule: 11 round keys */
    uint32_t words[44]; /* the same, a column per little-endian word (how the rounds use it) */
    uint8_t k1[16], k2[16]; /* CMAC's subkeys */
} tandem_mac_key_t;

/* Expand a 16-byte key for the functions below. */
void tandem_mac_key_init(tandem_mac_key_t *k, const uint8_t key[TANDEM_MAC_KEY_LEN]);

/* AES-128 of one block (FIPS 197), in place. */
void tandem_aes128_encrypt(const tandem_mac_key_t *k, uint8_t block[16]);

/* The whole 16-byte CMAC of msg[0..n). */
void tandem_cmac(const tandem_mac_key_t *k, const uint8_t *msg, uint32_t n, uint8_t tag[16]);

/* The truncated MAC of a frame (above). dlc over 8 is taken as 8. */
uint32_t tandem_mac_frame(const tandem_mac_key_t *k, uint16_t id, const uint8_t *data, uint8_t dlc, uint32_t a,
                          uint32_t b);

#endif
