/* boot_key.c - the bus key's slot in flash (boot.h), and the two values
 * SecurityAccess and the key's wrapping are made of; read by the bootloader
 * (its UDS services: boot_security.c) and by the application at start (a
 * board's port). docs/bootloader.md "The bus key". */
#include "boot.h"
#include "boot_priv.h"
#include "tandem_mac.h"

/* the slot: magic, the key, and a check over both (24 bytes: three double words, the STM32's programming
 * unit) at the start of its own sector */
typedef struct {
    uint32_t magic;
    uint8_t key[BOOT_KEY_LEN];
    uint32_t check; /* boot_crc32 of the key, XOR magic */
} key_slot_t;
_Static_assert(sizeof(key_slot_t) == 24, "the key slot is three double words");

bool boot_key_read(const boot_flash_t *fl, uint8_t key[BOOT_KEY_LEN])
{
    key_slot_t s;
    if (!fl->key_addr || fl->read(fl->ctx, fl->key_addr, (uint8_t *)&s, sizeof s) != 0 || s.magic != BOOT_KEY_MAGIC ||
        s.check != (boot_crc32(0, s.key, BOOT_KEY_LEN) ^ BOOT_KEY_MAGIC)) {
        return false;
    }
    for (unsigned i = 0; i < BOOT_KEY_LEN; ++i) {
        key[i] = s.key[i];
    }
    return true;
}

int boot_key_write(const boot_flash_t *fl, const uint8_t key[BOOT_KEY_LEN])
{
    key_slot_t s = {.magic = BOOT_KEY_MAGIC};
    for (unsigned i = 0; i < BOOT_KEY_LEN; ++i) {
        s.key[i] = key[i];
    }
    s.check = boot_crc32(0, s.key, BOOT_KEY_LEN) ^ BOOT_KEY_MAGIC;
    uint8_t back[BOOT_KEY_LEN];
    boot_kick(fl);
    if (!fl->key_addr || fl->erase(fl->ctx, fl->key_addr) != 0 ||
        fl->program(fl->ctx, fl->key_addr, (const uint8_t *)&s, sizeof s) != 0 || !boot_key_read(fl, back)) {
        return -1;
    }
    for (unsigned i = 0; i < BOOT_KEY_LEN; ++i) {
        if (back[i] != key[i]) {
            return -1;
        }
    }
    return 0;
}

/* the first four bytes of the CMAC under key of a 4-byte label and a 4-byte value */
static void labelled(const uint8_t key[BOOT_KEY_LEN], const char label[4], uint32_t v, uint8_t out[16])
{
    tandem_mac_key_t k;
    tandem_mac_key_init(&k, key);
    const uint8_t m[8] = {(uint8_t)label[0], (uint8_t)label[1], (uint8_t)label[2], (uint8_t)label[3],
                          (uint8_t)(v >> 24), (uint8_t)(v >> 16), (uint8_t)(v >> 8), (uint8_t)v};
    tandem_cmac(&k, m, sizeof m, out);
}

void boot_security_answer(const uint8_t key[BOOT_KEY_LEN], uint32_t seed, uint8_t answer[4])
{
    uint8_t t[16];
    labelled(key, "TSA1", seed, t); /* the sendKey of a tester that holds the key */
    for (unsigned i = 0; i < 4u; ++i) {
        answer[i] = t[i];
    }
}

void boot_key_wrap(const uint8_t key[BOOT_KEY_LEN], uint32_t seed, uint8_t pad[BOOT_KEY_LEN])
{
    labelled(key, "TKW1", seed, pad); /* the new key travels XORed with this: only a holder of the old one reads it */
}
