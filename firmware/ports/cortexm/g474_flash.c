/* g474_flash.c - the STM32G474's flash as the bootloader's boot_flash_t: in
 * its default dual-bank layout, 2 KiB pages in two banks of 256 KiB. A page
 * erases to 0xFF; programming goes a double word (8 bytes) at a time, each
 * once after an erase (its ECC), so writes start on a double word and a
 * partial last one is padded with 0xFF: the bootloader's blocks are whole
 * double words (boot.h), only an image's tail is not. */
#include "boot.h"
#include "g474_layout.h"
#include "board.h"
#include "stm32g4.h"

#define BANK_SIZE (256u * 1024u)

/* the part this layout is for: 512 KiB (the chip says how much it has); a 128 or 256 KiB G474 has its
 * second bank elsewhere and no page where the descriptor would be: nothing is read or written there, so
 * the bootloader stays, answers, and refuses to erase (7F 31 72) */
static bool this_part(void) { return (uint32_t)FLASHSIZE_KIB * 1024u == BOOT_G474_SIZE; }

/* [addr, addr + n) inside the flash; with write, outside the bootloader's code (its last page, the key
 * slot, is the one it writes): the driver keeps to the layout whatever its caller asks */
static bool may(uint32_t addr, uint32_t n, bool write)
{
    const uint32_t off = addr - BOOT_G474_BASE;
    if (!this_part() || off >= BOOT_G474_SIZE || n > BOOT_G474_SIZE - off) {
        return false;
    }
    return !write || addr >= BOOT_G474_KEY_ADDR;
}

/* unlocked, no error left from before, the ART caches off (they would keep what an erase or programming
 * changes; ST's HAL turns both off for an erase, and the instruction cache can be reset only while it is
 * off); false in single-bank mode, whose 4 KiB pages this layout does not know */
static bool begin(void)
{
    if (!(FLASH_OPTR & FLASH_OPTR_DBANK)) {
        return false;
    }
    if (FLASH_CR & FLASH_CR_LOCK) {
        FLASH_KEYR = FLASH_KEY1;
        FLASH_KEYR = FLASH_KEY2;
    }
    while (FLASH_SR & FLASH_SR_BSY) {
    }
    FLASH_SR = FLASH_SR_ERRORS | FLASH_SR_EOP; /* write 1 to clear */
    FLASH_ACR &= ~(FLASH_ACR_ICEN | FLASH_ACR_DCEN);
    return true;
}

/* locked again, the caches flushed and back on */
static void end(void)
{
    FLASH_CR = FLASH_CR_LOCK;
    FLASH_ACR |= FLASH_ACR_ICRST | FLASH_ACR_DCRST;
    FLASH_ACR &= ~(FLASH_ACR_ICRST | FLASH_ACR_DCRST);
    FLASH_ACR |= FLASH_ACR_ICEN | FLASH_ACR_DCEN;
}

static int wait_done(void)
{
    /* an operation on bank 1 (the bootloader's, and the application's first 224 KiB) stalls the CPU's
     * fetch until it ends, so this loop runs only for bank 2: the kick before each operation
     * (boot_flash_t.kick) is what keeps the watchdog fed (docs/bootloader.md) */
    while (FLASH_SR & FLASH_SR_BSY) {
        board_watchdog_kick();
    }
    const uint32_t sr = FLASH_SR;
    FLASH_SR = sr & (FLASH_SR_ERRORS | FLASH_SR_EOP); /* write 1 to clear */
    return (sr & FLASH_SR_ERRORS) ? -1 : 0;
}

static int g474_erase(void *ctx, uint32_t addr)
{
    (void)ctx;
    const uint32_t off = addr - BOOT_G474_BASE;
    if (!may(addr, BOOT_G474_SECTOR, true) || off % BOOT_G474_SECTOR) {
        return -1;
    }
    if (!begin()) {
        return -1;
    }
    const uint32_t page = (off % BANK_SIZE) / BOOT_G474_SECTOR;
    FLASH_CR = FLASH_CR_PER | FLASH_CR_PNB(page) | (off >= BANK_SIZE ? FLASH_CR_BKER : 0u);
    FLASH_CR |= FLASH_CR_STRT;
    const int r = wait_done();
    end();
    return r;
}

static int g474_program(void *ctx, uint32_t addr, const uint8_t *d, uint32_t n)
{
    (void)ctx;
    if (!may(addr, n, true) || addr % 8u) {
        return -1;
    }
    if (!begin()) {
        return -1;
    }
    FLASH_CR = FLASH_CR_PG;
    int r = 0;
    for (uint32_t at = 0; at < n && r == 0; at += 8u) {
        uint32_t w[2] = {0xFFFFFFFFu, 0xFFFFFFFFu};
        for (uint32_t k = 0; k < 8u && at + k < n; ++k) {
            w[k / 4u] &= ~(0xFFu << (8u * (k % 4u)));
            w[k / 4u] |= (uint32_t)d[at + k] << (8u * (k % 4u));
        }
        REG(addr + at) = w[0];
        REG(addr + at + 4u) = w[1]; /* the second word starts the programming */
        r = wait_done();
    }
    end();
    return r;
}

static int g474_read(void *ctx, uint32_t addr, uint8_t *d, uint32_t n)
{
    (void)ctx;
    return may(addr, n, false) ? g474_flash_read(addr, d, n) : -1; /* -1 too on an ECC error (the NMI's) */
}

static void kick(void *ctx)
{
    (void)ctx;
    board_watchdog_kick();
}

const boot_flash_t g474_flash = {BOOT_G474_BASE, BOOT_G474_SIZE, BOOT_G474_SECTOR, BOOT_G474_APP_START,
                                 BOOT_G474_BASE + BOOT_G474_SIZE, g474_erase, g474_program, g474_read, 0,
                                 BOOT_G474_RAM_BASE, BOOT_G474_RAM_SIZE,
                                 /* no seed source yet (the RNG needs its 48 MHz clock set up): a provisioned key is
                                  * not replaced over the bus on this board (docs/bootloader.md) */
                                 BOOT_G474_KEY_ADDR, 0, TANDEM_BOARD_G474, kick};
