/* boot.h - the bootloader: a UDS (ISO 14229) server over ISO-TP (ISO 15765-2)
 * on classic CAN that puts an application image into its own region of a NOR
 * flash, and the rule that decides whether that image may run. Portable C11
 * with no library beyond <stdint.h>/<stdbool.h>: the board's bootloader and
 * the host's (ports/linux/boot_main.c, on ports/sim's model of the G474's
 * flash) are this code.
 *
 * The flash (docs/bootloader.md has the picture):
 *   [base, app_start)            the bootloader itself: never written by it
 *   [app_start, desc)            the application image
 *   [desc, app_end)              its last sector: the descriptor (boot_desc_t),
 *                                written last, after the image's CRC matched
 * An erase clears the descriptor before anything else, and the descriptor is
 * programmed only once the whole image reads back with the CRC the tester
 * gave: whenever power goes, the flash holds either a complete, checked image
 * or no valid descriptor, and the bootloader stays in charge. */
#ifndef BOOT_H
#define BOOT_H

#include <stdbool.h>
#include <stdint.h>

#include "hal_can.h"
#include "image_header.h"

typedef struct {
    uint32_t base, size, sector;  /* the whole flash; the erase unit */
    uint32_t app_start, app_end;  /* the application region, sector-aligned */
    int (*erase)(void *ctx, uint32_t addr);                                /* the sector at addr to 0xFF; 0 ok */
    int (*program)(void *ctx, uint32_t addr, const uint8_t *d, uint32_t n);  /* NOR: clears bits only; 0 ok */
    int (*read)(void *ctx, uint32_t addr, uint8_t *d, uint32_t n);           /* 0 ok */
    void *ctx;
    uint32_t ram_base, ram_size;  /* the RAM an application's initial stack pointer must lie in */
    /* the bus key's slot (boot_key.c): a sector of its own outside the application region, or 0: none */
    uint32_t key_addr;
    /* a random 32-bit number for a SecurityAccess seed (a hardware RNG on a board), or NULL: the
     * bootloader then cannot unlock, and a provisioned key cannot be replaced over the bus */
    uint32_t (*random)(void *ctx);
    /* the board an image must name in its header to be committed (image_header.h: TANDEM_BOARD_...) */
    uint32_t board;
    /* called before every erase, every program and every few hundred bytes read back, or NULL: where
     * the board kicks its watchdog. On the STM32G474 the CPU stalls through an erase of the bank it runs
     * from (about 22 ms a page), so no loop around the erase can kick it: only this, between pages. */
    void (*kick)(void *ctx);
} boot_flash_t;

/* A response pending (7F sid 78) is sent before any operation that can outlast P2server (50 ms): an
 * erase, the CRC check, a block of more than BOOT_QUICK_BLOCK bytes; and again every
 * BOOT_PENDING_SECTORS sectors of an erase, well inside P2*server (5 s): 64 pages take 1.6 s at the
 * STM32G474's slowest (24.5 ms a page, docs/bootloader.md). */
#define BOOT_PENDING_SECTORS 64u
/* 256 double words: 23 ms of programming at 90.8 us each, half of P2server */
#define BOOT_QUICK_BLOCK 2048u

/* The bus key (firmware/proto/tandem_mac.h) in its slot: 16 bytes, written only in the programming
 * session (2E F1A0), and where one is there already, only after SecurityAccess with it. */
#define BOOT_KEY_LEN 16u
#define BOOT_KEY_MAGIC 0x3159454Bu /* "KEY1" */
/* The provisioned key into key; false where the slot is erased, torn or never written. */
bool boot_key_read(const boot_flash_t *fl, uint8_t key[BOOT_KEY_LEN]);
/* Erase the slot's sector, program the key, read it back; 0, or -1. */
int boot_key_write(const boot_flash_t *fl, const uint8_t key[BOOT_KEY_LEN]);
/* SecurityAccess's answer to a seed (27 02): the first 4 bytes of AES-CMAC(key, "TSA1" seed). */
void boot_security_answer(const uint8_t key[BOOT_KEY_LEN], uint32_t seed, uint8_t answer[4]);
/* The pad a new key is XORed with on the wire after an unlock with seed: AES-CMAC(old key, "TKW1" seed). */
void boot_key_wrap(const uint8_t key[BOOT_KEY_LEN], uint32_t seed, uint8_t pad[BOOT_KEY_LEN]);

#define BOOT_DESC_MAGIC 0x544E4442u /* "BDNT" */
/* the application's word to its bootloader across a reset: stay and answer
 * the programming session (the first word of RAM, .noinit, in both images) */
#define BOOT_REQUEST_MAGIC 0xB007B007u
typedef struct {
    uint32_t magic, addr, size, crc, check; /* check = ~(magic ^ addr ^ size ^ crc) */
} boot_desc_t;

/* Starts of an image that checks but may not come up (it faults, hangs, resets itself): a word kept over
 * resets (.noinit, after boot_request and the session word, in both images) that the bootloader steps
 * before each start and the application clears once it has run a second (main.c). After BOOT_TRIES_MAX
 * starts that never got there, the bootloader stays and answers UDS: such an image is replaced over CAN,
 * never only by a debugger. */
#define BOOT_TRIES_MAGIC 0x7B1E5000u /* the word's high 24 bits; its low 8 the starts */
#define BOOT_TRIES_MAX 3u
/* Whether to start the image once more: *tries stepped (true), or cleared for the next reset to try
 * again (false: stay). power_on: a power-up, after which RAM holds noise: the count starts again. */
bool boot_try_start(volatile uint32_t *tries, bool power_on);

typedef enum {
    BOOT_APP_VALID = 0,
    BOOT_APP_NO_DESCRIPTOR,  /* erased, never completed, or a power cut before the commit */
    BOOT_APP_BAD_DESCRIPTOR, /* a descriptor that does not check or points outside the region */
    BOOT_APP_CRC_MISMATCH,   /* the image changed after it was committed */
    BOOT_APP_NOT_FOR_BOARD,  /* its vector table does not fit this board: no stack in RAM, no reset vector
                              * (Thumb) inside the image */
} boot_app_state_t;

/* Whether the image of size bytes at addr starts with a Cortex-M vector table for this board: at least the
 * 16 core vectors, the initial stack pointer inside RAM (word-aligned, up to its top), the reset vector a
 * Thumb address inside the image, every other core vector but the reserved 7-10 0 or a Thumb address
 * inside the image; and entry 7 the address of its header (image_header.h), which names this board and
 * addr as the address it was linked for. The bootloader commits (and starts) nothing else: on a board, an
 * image that cannot start could then only be replaced with a debugger. */
bool boot_image_fits(const boot_flash_t *fl, uint32_t addr, uint32_t size);
/* the header at `at` of the image of size bytes at addr: inside it, "TNDM", this board, linked for addr */
bool boot_image_header_ok(const boot_flash_t *fl, uint32_t addr, uint32_t size, uint32_t at);

uint32_t boot_desc_addr(const boot_flash_t *fl);
/* CRC-32 of IEEE 802.3 (as zlib's crc32: start with 0, chain the result) */
uint32_t boot_crc32(uint32_t crc, const uint8_t *d, uint32_t n);
/* May the application run? *d gets the descriptor read (when there is one). */
boot_app_state_t boot_app_check(const boot_flash_t *fl, boot_desc_t *d);
const char *boot_app_state_text(boot_app_state_t s);
/* Program the descriptor of the image at addr (size bytes, its CRC): the
 * commit, once the image read back with that CRC (boot_uds.c's check). */
int boot_commit(const boot_flash_t *fl, uint32_t addr, uint32_t size, uint32_t crc);

/* the UDS server */
#define BOOT_ISOTP_MAX 4095u
/* maxNumberOfBlockLength: SID, counter and 4088 bytes, whole double words
 * (the STM32's programming unit) */
#define BOOT_BLOCK_MAX 4090u

typedef struct {
    const boot_flash_t *fl;
    void (*send)(void *ctx, const hal_can_frame_t *f);
    void *ctx;
    uint8_t session; /* 1 default, 2 programming */
    /* ISO-TP reception */
    uint8_t rx[BOOT_ISOTP_MAX];
    uint32_t rx_len, rx_got;
    uint8_t rx_sn;
    bool rx_busy;
    /* the programming sequence */
    uint32_t erased_lo, erased_hi;       /* erased since the last commit: [lo, hi) */
    uint32_t dl_addr, dl_size, dl_done;  /* the download */
    uint8_t dl_next, dl_last;            /* block counters: expected, last accepted */
    bool dl_active, dl_complete, reset_requested;
    uint32_t requests;                   /* complete requests handled */
    /* SecurityAccess (boot_key.c): the seed given (0: none asked), unlocked by its answer, wrong answers */
    uint32_t seed;
    bool unlocked;
    uint8_t bad_answers;
} boot_t;

/* Start the server; with answer_session it sends the programming session's
 * positive response at once (the application handed over on a 10 02). */
void boot_init(boot_t *b, const boot_flash_t *fl, void (*send)(void *ctx, const hal_can_frame_t *f), void *ctx,
               bool answer_session);
/* One frame addressed to it (UDS_REQUEST, tandem.dbc). */
void boot_on_frame(boot_t *b, const hal_can_frame_t *f);

#endif
