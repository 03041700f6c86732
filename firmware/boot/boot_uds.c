/* boot_uds.c - the bootloader's UDS server (ISO 14229-1) over ISO-TP
 * (ISO 15765-2, classic CAN, no padding) (boot.h). Services:
 *   10 01/02   DiagnosticSessionControl: default, programming
 *   11 01      ECUReset (hard): the port decides what runs next (boot_t.reset_requested)
 *   3E 00      TesterPresent
 *   22 F1 80   ReadDataByIdentifier bootSoftwareIdentification: "BT1" (the
 *              application's F1 81 is refused here: requestOutOfRange)
 *   31 01 FF00 RoutineControl eraseMemory [44 addr len]: the descriptor first, then the sectors
 *   34         RequestDownload [00 44 addr size] into erased flash of the application region
 *   36         TransferData [counter data]: the block after the last, or the last again (no rewrite)
 *   37         RequestTransferExit: every byte of the download received
 *   31 01 0202 RoutineControl check CRC-32 [crc]: the image read back; commits the descriptor on a match
 *              of an image that starts with a vector table for this board (else NRC 0x31, nothing committed)
 *   27 01/02   SecurityAccess (programming session): a seed, then its answer made with the provisioned bus
 *              key (boot_security_answer); no key provisioned: the seed is 0 (nothing to unlock); three
 *              wrong answers lock it until a reset (NRC 0x36)
 *   2E F1 A0   WriteDataByIdentifier the bus key [16 bytes] (programming session): into an empty slot as
 *              sent; over a provisioned key only when unlocked, the new key XORed with boot_key_wrap's pad
 *   22 F1 A0   whether a bus key is provisioned: 01 or 00 (never the key)
 * Where a bus key is held, erase, download and the CRC check need SecurityAccess first (7F .. 33): whoever
 * may replace the image could otherwise read or replace the key.
 * Writes outside [app_start, descriptor) and the key slot are refused (requestOutOfRange). */
#include <stddef.h>

#include "boot.h"
#include "boot_priv.h"
#include "tandem_proto.h"

enum { ROUTINE_ERASE = 0xFF00, ROUTINE_CHECK_CRC = 0x0202 };

static uint32_t be32(const uint8_t *p)
{
    return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3];
}

/* a response of up to 7 bytes: one ISO-TP single frame */
void boot_respond(boot_t *b, const uint8_t *d, uint32_t n)
{
    hal_can_frame_t f = {.id = TANDEM_PROTO_UDS_RESPONSE_FRAME_ID, .dlc = (uint8_t)(n + 1u)};
    f.data[0] = (uint8_t)n;
    for (uint32_t i = 0; i < n; ++i) {
        f.data[1u + i] = d[i];
    }
    b->send(b->ctx, &f);
}

void boot_refuse(boot_t *b, uint8_t sid, uint8_t nrc)
{
    const uint8_t r[3] = {0x7F, sid, nrc};
    boot_respond(b, r, 3);
}

static void session_reply(boot_t *b, uint8_t sub)
{
    /* P2server 50 ms, P2*server 5000 ms (in 10 ms) */
    const uint8_t r[6] = {0x50, sub, 0x00, 0x32, 0x01, 0xF4};
    boot_respond(b, r, 6);
}

void boot_init(boot_t *b, const boot_flash_t *fl, void (*send)(void *ctx, const hal_can_frame_t *f), void *ctx,
               bool answer_session)
{
    *b = (boot_t){.fl = fl, .send = send, .ctx = ctx, .session = answer_session ? 2 : 1};
    if (answer_session) {
        session_reply(b, 0x02);
    }
}

/* [lo, lo + n) inside the image part of the application region */
static bool in_image(const boot_t *b, uint32_t lo, uint32_t n)
{
    const uint32_t hi = boot_desc_addr(b->fl);
    return lo >= b->fl->app_start && lo < hi && n <= hi - lo;
}

static void erase(boot_t *b, const uint8_t *d, uint32_t n)
{
    const uint32_t sec = b->fl->sector;
    b->erased_lo = b->erased_hi = 0; /* whatever an earlier erase left, this one decides */
    if (n != 13 || d[4] != 0x44) {
        boot_refuse(b, 0x31, NRC_LENGTH);
        return;
    }
    const uint32_t lo = be32(d + 5), len = be32(d + 9);
    if (len == 0 || (lo - b->fl->base) % sec != 0 || !in_image(b, lo, len)) {
        boot_refuse(b, 0x31, NRC_RANGE);
        return;
    }
    const uint32_t hi = lo + (len + sec - 1u) / sec * sec;
    b->dl_active = b->dl_complete = false;
    /* the descriptor first, then the image's sectors; a response pending before the first and again every
     * BOOT_PENDING_SECTORS (the tester waits P2* after each), the watchdog kicked before each (boot.h) */
    uint32_t a = boot_desc_addr(b->fl), k = 0;
    for (;;) {
        if (k++ % BOOT_PENDING_SECTORS == 0) {
            boot_refuse(b, 0x31, NRC_PENDING);
        }
        boot_kick(b->fl);
        if (b->fl->erase(b->fl->ctx, a) != 0) {
            boot_refuse(b, 0x31, NRC_PROGRAMMING);
            return;
        }
        a = a == boot_desc_addr(b->fl) ? lo : a + sec;
        if (a >= hi) {
            break;
        }
    }
    b->erased_lo = lo;
    b->erased_hi = hi;
    const uint8_t r[5] = {0x71, 0x01, 0xFF, 0x00, 0x00};
    boot_respond(b, r, 5);
}

static void check_crc(boot_t *b, const uint8_t *d, uint32_t n)
{
    if (n != 8) {
        boot_refuse(b, 0x31, NRC_LENGTH);
        return;
    }
    if (!b->dl_complete) {
        boot_refuse(b, 0x31, NRC_SEQUENCE);
        return;
    }
    boot_refuse(b, 0x31, NRC_PENDING); /* reading back 478 KiB, and the commit, can outlast P2server */
    uint32_t crc;
    if (boot_crc_of(b->fl, b->dl_addr, b->dl_size, &crc) != 0) {
        boot_refuse(b, 0x31, NRC_PROGRAMMING);
        return;
    }
    uint8_t r[5] = {0x71, 0x01, 0x02, 0x02, 0x01}; /* status 1: the image does not match; nothing committed */
    boot_desc_t desc;
    if (crc == be32(d + 4) && b->dl_addr == b->fl->app_start && !boot_image_fits(b->fl, b->dl_addr, b->dl_size)) {
        /* whole and as sent, but no application for this board (random bytes, another core's image, a few
         * bytes): refused, nothing committed, the bootloader stays to take another */
        boot_refuse(b, 0x31, NRC_RANGE);
        return;
    }
    if (crc == be32(d + 4) && b->dl_addr == b->fl->app_start) {
        if (boot_commit(b->fl, b->dl_addr, b->dl_size, crc) != 0 || boot_app_check(b->fl, &desc) != BOOT_APP_VALID) {
            boot_refuse(b, 0x31, NRC_PROGRAMMING);
            return;
        }
        r[4] = 0x00;
        b->erased_lo = b->erased_hi = 0; /* a new image needs a new erase */
        b->dl_complete = false;
    }
    boot_respond(b, r, 5);
}

static void routine(boot_t *b, const uint8_t *d, uint32_t n)
{
    if (n < 4) {
        boot_refuse(b, 0x31, NRC_LENGTH);
        return;
    }
    if (b->session != 2) { /* the session before the subfunction (ISO 14229-1's order) */
        boot_refuse(b, 0x31, NRC_SESSION);
        return;
    }
    if (d[1] != 0x01) {
        boot_refuse(b, 0x31, NRC_SUBFUNCTION);
        return;
    }
    const uint32_t id = (uint32_t)d[2] << 8 | d[3];
    if (id == ROUTINE_ERASE) {
        erase(b, d, n);
    } else if (id == ROUTINE_CHECK_CRC) {
        check_crc(b, d, n);
    } else {
        boot_refuse(b, 0x31, NRC_RANGE);
    }
}

static void request_download(boot_t *b, const uint8_t *d, uint32_t n)
{
    if (n != 11 || d[2] != 0x44) {
        boot_refuse(b, 0x34, NRC_LENGTH);
        return;
    }
    const uint32_t lo = be32(d + 3), size = be32(d + 7);
    if (d[1] != 0x00 || size == 0 || !in_image(b, lo, size)) {
        boot_refuse(b, 0x34, NRC_RANGE);
        return;
    }
    if (lo < b->erased_lo || lo + size > b->erased_hi) {
        boot_refuse(b, 0x34, NRC_NOT_ACCEPTED); /* not erased since the last commit */
        return;
    }
    b->dl_addr = lo;
    b->dl_size = size;
    b->dl_done = 0;
    b->dl_next = 1;
    b->dl_last = 0;
    b->dl_active = true;
    b->dl_complete = false;
    const uint8_t r[4] = {0x74, 0x20, (uint8_t)(BOOT_BLOCK_MAX >> 8), (uint8_t)BOOT_BLOCK_MAX};
    boot_respond(b, r, 4);
}

static void transfer(boot_t *b, const uint8_t *d, uint32_t n)
{
    if (!b->dl_active) {
        boot_refuse(b, 0x36, NRC_SEQUENCE);
        return;
    }
    if (n < 3) {
        boot_refuse(b, 0x36, NRC_LENGTH); /* no counter, or no data */
        return;
    }
    const uint8_t r[2] = {0x76, d[1]};
    if (d[1] == b->dl_last && b->dl_done > 0) { /* the tester lost our answer and sent it again */
        boot_respond(b, r, 2);
        return;
    }
    if (d[1] != b->dl_next) {
        boot_refuse(b, 0x36, NRC_COUNTER);
        return;
    }
    const uint32_t k = n - 2u;
    if (n > BOOT_BLOCK_MAX) {
        boot_refuse(b, 0x36, NRC_LENGTH); /* longer than maxNumberOfBlockLength */
        return;
    }
    if (k > b->dl_size - b->dl_done) {
        boot_refuse(b, 0x36, NRC_SUSPENDED); /* more than the download asked for */
        return;
    }
    if (k % 8u && k != b->dl_size - b->dl_done) {
        /* only the last block may end inside a double word: the next could not program the rest of it */
        boot_refuse(b, 0x36, NRC_RANGE);
        return;
    }
    if (k > BOOT_QUICK_BLOCK) {
        boot_refuse(b, 0x36, NRC_PENDING);
    }
    boot_kick(b->fl);
    if (b->fl->program(b->fl->ctx, b->dl_addr + b->dl_done, d + 2, k) != 0) {
        boot_refuse(b, 0x36, NRC_PROGRAMMING);
        return;
    }
    b->dl_done += k;
    b->dl_last = d[1];
    b->dl_next = (uint8_t)(d[1] + 1u);
    boot_respond(b, r, 2);
}

static void handle(boot_t *b, const uint8_t *d, uint32_t n)
{
    ++b->requests;
    const uint8_t sid = d[0], sub = n > 1 ? d[1] & 0x7Fu : 0, quiet = n > 1 ? d[1] & 0x80u : 0;
    switch (sid) {
    case 0x10:
        if (n != 2) {
            boot_refuse(b, sid, NRC_LENGTH);
        } else if (sub != 1 && sub != 2) {
            boot_refuse(b, sid, NRC_SUBFUNCTION);
        } else {
            b->session = sub;
            b->dl_active = false;
            b->unlocked = false; /* a session change locks again (ISO 14229) */
            b->seed = 0;
            if (!quiet) {
                session_reply(b, sub);
            }
        }
        return;
    case 0x11:
        if (n != 2 || sub != 1) {
            boot_refuse(b, sid, n != 2 ? NRC_LENGTH : NRC_SUBFUNCTION);
            return;
        }
        if (!quiet) {
            const uint8_t r[2] = {0x51, 0x01};
            boot_respond(b, r, 2);
        }
        b->reset_requested = true;
        return;
    case 0x3E:
        if (n != 2 || sub != 0) {
            boot_refuse(b, sid, n != 2 ? NRC_LENGTH : NRC_SUBFUNCTION);
        } else if (!quiet) {
            const uint8_t r[2] = {0x7E, 0x00};
            boot_respond(b, r, 2);
        }
        return;
    case 0x22:
        if (n != 3) {
            boot_refuse(b, sid, NRC_LENGTH);
        } else if (d[1] == 0xF1 && d[2] == 0x80) {
            const uint8_t r[6] = {0x62, 0xF1, 0x80, 'B', 'T', '1'};
            boot_respond(b, r, 6);
        } else if (((uint32_t)d[1] << 8 | d[2]) == DID_BUS_KEY && b->fl->key_addr) {
            uint8_t k[BOOT_KEY_LEN];
            const uint8_t r[4] = {0x62, 0xF1, 0xA0, boot_key_read(b->fl, k) ? 1u : 0u};
            boot_respond(b, r, 4);
        } else {
            boot_refuse(b, sid, NRC_RANGE);
        }
        return;
    case 0x27: boot_security_access(b, d, n); return;
    case 0x2E: boot_write_key(b, d, n); return;
    case 0x31:
        if (b->session == 2 && !boot_may_program(b)) {
            boot_refuse(b, sid, NRC_SECURITY);
        } else {
            routine(b, d, n);
        }
        return;
    case 0x34:
    case 0x36:
    case 0x37:
        if (b->session != 2) {
            boot_refuse(b, sid, NRC_SESSION);
        } else if (!boot_may_program(b)) {
            boot_refuse(b, sid, NRC_SECURITY);
        } else if (sid == 0x34) {
            request_download(b, d, n);
        } else if (sid == 0x36) {
            transfer(b, d, n);
        } else if (!b->dl_active || b->dl_done != b->dl_size) {
            boot_refuse(b, sid, NRC_SEQUENCE);
        } else {
            b->dl_active = false;
            b->dl_complete = true;
            const uint8_t r[1] = {0x77};
            boot_respond(b, r, 1);
        }
        return;
    default: boot_refuse(b, sid, NRC_SERVICE); return;
    }
}

void boot_on_frame(boot_t *b, const hal_can_frame_t *f)
{
    if (f->id != TANDEM_PROTO_UDS_REQUEST_FRAME_ID || f->dlc < 1) {
        return;
    }
    const uint8_t pci = f->data[0] >> 4;
    if (pci == 0) { /* single frame: a new request, whatever was in progress */
        const uint32_t n = f->data[0] & 15u;
        b->rx_busy = false;
        if (n >= 1 && n + 1u <= f->dlc) {
            handle(b, f->data + 1, n);
        }
    } else if (pci == 1 && f->dlc == 8) { /* first frame */
        const uint32_t n = (uint32_t)(f->data[0] & 15u) << 8 | f->data[1];
        if (n < 8) {
            b->rx_busy = false;
            return;
        }
        for (uint32_t i = 0; i < 6; ++i) {
            b->rx[i] = f->data[2 + i];
        }
        b->rx_len = n;
        b->rx_got = 6;
        b->rx_sn = 1;
        b->rx_busy = true;
        const hal_can_frame_t fc = {.id = TANDEM_PROTO_UDS_RESPONSE_FRAME_ID, .dlc = 3, .data = {0x30, 0x00, 0x00}};
        b->send(b->ctx, &fc); /* clear to send, all blocks, no separation time */
    } else if (pci == 2 && b->rx_busy) { /* consecutive frame */
        if ((f->data[0] & 15u) != b->rx_sn) {
            b->rx_busy = false; /* a frame lost: the request is dropped, the tester times out and repeats */
            return;
        }
        b->rx_sn = (uint8_t)((b->rx_sn + 1u) & 15u);
        for (uint32_t i = 1; i < f->dlc && b->rx_got < b->rx_len; ++i) {
            b->rx[b->rx_got++] = f->data[i];
        }
        if (b->rx_got == b->rx_len) {
            b->rx_busy = false;
            handle(b, b->rx, b->rx_len);
        }
    }
}
