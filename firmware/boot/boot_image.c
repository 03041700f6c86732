/* boot_image.c - the descriptor and the boot decision (boot.h). */
#include "boot.h"
#include "boot_priv.h"

uint32_t boot_desc_addr(const boot_flash_t *fl) { return fl->app_end - fl->sector; }

uint32_t boot_crc32(uint32_t crc, const uint8_t *d, uint32_t n)
{
    /* reflected polynomial 0x04C11DB7, a nibble at a time (a 64-byte table) */
    static const uint32_t t[16] = {0x00000000u, 0x1DB71064u, 0x3B6E20C8u, 0x26D930ACu, 0x76DC4190u, 0x6B6B51F4u,
                                   0x4DB26158u, 0x5005713Cu, 0xEDB88320u, 0xF00F9344u, 0xD6D6A3E8u, 0xCB61B38Cu,
                                   0x9B64C2B0u, 0x86D3D2D4u, 0xA00AE278u, 0xBDBDF21Cu};
    crc = ~crc;
    for (uint32_t i = 0; i < n; ++i) {
        crc ^= d[i];
        crc = (crc >> 4) ^ t[crc & 15u];
        crc = (crc >> 4) ^ t[crc & 15u];
    }
    return ~crc;
}

int boot_crc_of(const boot_flash_t *fl, uint32_t addr, uint32_t size, uint32_t *crc)
{
    uint8_t buf[256];
    *crc = 0;
    for (uint32_t at = 0; at < size; at += sizeof buf) {
        const uint32_t n = size - at < sizeof buf ? size - at : (uint32_t)sizeof buf;
        boot_kick(fl); /* 478 KiB take 0.6 s at 16 MHz, before the clock is raised (docs/bootloader.md) */
        if (fl->read(fl->ctx, addr + at, buf, n) != 0) {
            return -1;
        }
        *crc = boot_crc32(*crc, buf, n);
    }
    return 0;
}

static uint32_t desc_check(const boot_desc_t *d) { return ~(d->magic ^ d->addr ^ d->size ^ d->crc); }

boot_app_state_t boot_app_check(const boot_flash_t *fl, boot_desc_t *d)
{
    if (fl->read(fl->ctx, boot_desc_addr(fl), (uint8_t *)d, sizeof *d) != 0 || d->magic == 0xFFFFFFFFu) {
        return BOOT_APP_NO_DESCRIPTOR;
    }
    if (d->magic != BOOT_DESC_MAGIC || d->check != desc_check(d) || d->addr != fl->app_start || d->size == 0 ||
        d->size > boot_desc_addr(fl) - fl->app_start) {
        return BOOT_APP_BAD_DESCRIPTOR;
    }
    uint32_t crc;
    if (boot_crc_of(fl, d->addr, d->size, &crc) != 0) {
        return BOOT_APP_CRC_MISMATCH;
    }
    if (crc != d->crc) {
        return BOOT_APP_CRC_MISMATCH;
    }
    return boot_image_fits(fl, d->addr, d->size) ? BOOT_APP_VALID : BOOT_APP_NOT_FOR_BOARD;
}

/* n little-endian words, as the core reads them */
static void words_le(const uint8_t *raw, uint32_t *w, int n)
{
    for (int k = 0; k < n; ++k) {
        w[k] = (uint32_t)raw[4 * k] | (uint32_t)raw[4 * k + 1] << 8 | (uint32_t)raw[4 * k + 2] << 16 |
               (uint32_t)raw[4 * k + 3] << 24;
    }
}

bool boot_image_fits(const boot_flash_t *fl, uint32_t addr, uint32_t size)
{
    uint8_t raw[64];
    if (size < sizeof raw || fl->read(fl->ctx, addr, raw, sizeof raw) != 0) {
        return false;
    }
    uint32_t v[16];
    words_le(raw, v, 16);
    const bool stack = v[0] > fl->ram_base && v[0] - fl->ram_base <= fl->ram_size && (v[0] & 3u) == 0;
    /* a handler: a Thumb address (bit 0 set) inside the image; entries 7 to 10 are the core's reserved ones */
    const bool reset = (v[1] & 1u) && v[1] - 1u >= addr && v[1] - 1u - addr < size;
    bool others = true;
    for (int k = 2; k < 16; ++k) {
        const bool reserved = k >= TANDEM_IMAGE_HEADER_VECTOR && k <= 10;
        others = others && (reserved || v[k] == 0 || ((v[k] & 1u) && v[k] - 1u >= addr && v[k] - 1u - addr < size));
    }
    return stack && reset && others && boot_image_header_ok(fl, addr, size, v[TANDEM_IMAGE_HEADER_VECTOR]);
}

bool boot_image_header_ok(const boot_flash_t *fl, uint32_t addr, uint32_t size, uint32_t at)
{
    /* inside the image, word-aligned, whole */
    if ((at & 3u) || at < addr || at - addr > size || size - (at - addr) < sizeof(tandem_image_header_t)) {
        return false;
    }
    uint8_t raw[sizeof(tandem_image_header_t)];
    if (fl->read(fl->ctx, at, raw, sizeof raw) != 0) {
        return false;
    }
    uint32_t h[4];
    words_le(raw, h, 4);
    /* for this board, linked where it lies, a layout this bootloader knows */
    return h[0] == TANDEM_IMAGE_MAGIC && h[1] == fl->board && h[2] == addr && h[3] == TANDEM_IMAGE_VERSION;
}

const char *boot_app_state_text(boot_app_state_t s)
{
    switch (s) {
    case BOOT_APP_VALID: return "a checked application";
    case BOOT_APP_NO_DESCRIPTOR: return "no application (none was completed since the last erase)";
    case BOOT_APP_BAD_DESCRIPTOR: return "a damaged application descriptor";
    case BOOT_APP_CRC_MISMATCH: return "an application whose CRC no longer matches";
    case BOOT_APP_NOT_FOR_BOARD: return "an image whose vector table does not fit this board";
    }
    return "?";
}

bool boot_try_start(volatile uint32_t *tries, bool power_on)
{
    const uint32_t w = *tries;
    const uint32_t n = power_on || (w & ~0xFFu) != BOOT_TRIES_MAGIC ? 0u : (w & 0xFFu);
    if (n >= BOOT_TRIES_MAX) {
        *tries = BOOT_TRIES_MAGIC; /* stay now; after the next reset (the tester's, once flashed), try again */
        return false;
    }
    *tries = BOOT_TRIES_MAGIC | (n + 1u);
    return true;
}

int boot_commit(const boot_flash_t *fl, uint32_t addr, uint32_t size, uint32_t crc)
{
    boot_desc_t d = {BOOT_DESC_MAGIC, addr, size, crc, 0};
    d.check = desc_check(&d);
    boot_kick(fl);
    return fl->program(fl->ctx, boot_desc_addr(fl), (const uint8_t *)&d, sizeof d);
}
