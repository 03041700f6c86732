/* boot_security.c - the bootloader's UDS services for the bus key (boot.h,
 * boot_uds.c's list): SecurityAccess (27 01/02) and the key written (2E F1A0)
 * in the programming session. */
#include "boot.h"
#include "boot_priv.h"

bool boot_may_program(boot_t *b)
{
    uint8_t key[BOOT_KEY_LEN];
    return b->unlocked || !boot_key_read(b->fl, key);
}

void boot_security_access(boot_t *b, const uint8_t *d, uint32_t n)
{
    uint8_t key[BOOT_KEY_LEN];
    const uint8_t sub = n > 1 ? d[1] & 0x7Fu : 0;
    if (b->session != 2) {
        boot_refuse(b, 0x27, NRC_SESSION);
    } else if (sub != 1 && sub != 2) {
        boot_refuse(b, 0x27, NRC_SUBFUNCTION);
    } else if (n != (sub == 1 ? 2u : 6u)) {
        boot_refuse(b, 0x27, NRC_LENGTH);
    } else if (b->bad_answers >= 3) {
        boot_refuse(b, 0x27, NRC_ATTEMPTS); /* until a reset */
    } else if (sub == 1) {
        const bool keyed = boot_key_read(b->fl, key);
        if (keyed && !b->fl->random) {
            boot_refuse(b, 0x27, NRC_CONDITIONS);
            return;
        }
        uint32_t seed = 0; /* 0: nothing to unlock (no key held), or unlocked already (ISO 14229) */
        if (keyed && !b->unlocked) {
            while (seed == 0) {
                seed = b->fl->random(b->fl->ctx);
            }
            b->seed = seed; /* an unlock keeps its seed: the key write's pad is made from it */
        }
        const uint8_t r[6] = {0x67, 0x01, (uint8_t)(seed >> 24), (uint8_t)(seed >> 16), (uint8_t)(seed >> 8),
                              (uint8_t)seed};
        boot_respond(b, r, 6);
    } else if (b->seed == 0 || b->unlocked || !boot_key_read(b->fl, key)) {
        boot_refuse(b, 0x27, NRC_SEQUENCE); /* no seed asked for, or unlocked already */
    } else {
        uint8_t want[4];
        boot_security_answer(key, b->seed, want);
        const bool ok = want[0] == d[2] && want[1] == d[3] && want[2] == d[4] && want[3] == d[5];
        if (!ok) {
            b->bad_answers++;
            b->seed = 0; /* a new seed for the next try */
            b->unlocked = false;
            boot_refuse(b, 0x27, b->bad_answers >= 3 ? NRC_ATTEMPTS : NRC_INVALID_KEY);
            return;
        }
        b->unlocked = true;
        const uint8_t r[2] = {0x67, 0x02};
        boot_respond(b, r, 2);
    }
}

void boot_write_key(boot_t *b, const uint8_t *d, uint32_t n)
{
    uint8_t old[BOOT_KEY_LEN], key[BOOT_KEY_LEN];
    if (n < 3) {
        boot_refuse(b, 0x2E, NRC_LENGTH);
        return;
    }
    if (((uint32_t)d[1] << 8 | d[2]) != DID_BUS_KEY || !b->fl->key_addr) {
        boot_refuse(b, 0x2E, NRC_RANGE);
        return;
    }
    if (n != 3u + BOOT_KEY_LEN) {
        boot_refuse(b, 0x2E, NRC_LENGTH);
        return;
    }
    if (b->session != 2) {
        boot_refuse(b, 0x2E, NRC_SESSION);
        return;
    }
    const bool keyed = boot_key_read(b->fl, old);
    if (keyed && !b->unlocked) {
        boot_refuse(b, 0x2E, NRC_SECURITY);
        return;
    }
    uint8_t pad[BOOT_KEY_LEN] = {0};
    if (keyed) {
        boot_key_wrap(old, b->seed, pad);
    }
    for (unsigned i = 0; i < BOOT_KEY_LEN; ++i) {
        key[i] = (uint8_t)(d[3u + i] ^ pad[i]);
    }
    if (boot_key_write(b->fl, key) != 0) {
        boot_refuse(b, 0x2E, NRC_PROGRAMMING);
        return;
    }
    b->unlocked = false; /* the next change needs the new key */
    b->seed = 0;
    const uint8_t r[3] = {0x6E, 0xF1, 0xA0};
    boot_respond(b, r, 3);
}
