/* sim_flash.h - the STM32G474's flash as its silicon behaves, behind the bootloader's boot_flash_t (the
 * host bootloader, ports/linux/boot_main.c, and the unit tests run the bootloader's code on it,
 * unchanged). What it models, on a simulated clock (nanoseconds, advanced by each operation):
 *  - a page erase and a double word's programming take their datasheet time (g474_silicon.h: typical or
 *    slowest, or any other), a read back its CRC's time;
 *  - each double word is erased, written or torn: programming one that is not erased fails as the G4's
 *    PROGERR does (an all-zero write excepted), and nothing of it changes;
 *  - a power cut at any instant, inside an operation too: a page erase cut leaves its first double words
 *    erased, one torn and the rest as they were; a programming cut leaves that double word torn. A torn
 *    double word holds noise and fails its ECC: reading it fails, as the G4's ECCD (an NMI, which
 *    boot_g474.c turns into a failed read) does, until its page is erased again;
 *  - the independent watchdog on the same clock, from its reload, prescaler and the LSI's frequency:
 *    where an operation runs past its timeout, the reset cuts the operation there (the CPU cannot kick
 *    while it stalls on the bank being written).
 * The clock moves only with the flash's operations and reads: the CPU's time between frames is not
 * modelled (the bootloader kicks the watchdog after each frame).
 * What it does not model: single-bit ECC corrections (ECCC), read-while-write between the banks (every
 * operation stalls the CPU here, as it does for bank 1, which the bootloader runs from), option bytes,
 * write protection, the flash's endurance and data retention. */
#ifndef SIM_FLASH_H
#define SIM_FLASH_H

#include <stdbool.h>
#include <stdint.h>

#include "boot.h"

enum { SIM_DW_ERASED = 0, SIM_DW_WRITTEN = 1, SIM_DW_TORN = 2 };

typedef struct {
    uint64_t erase_page_ns, program_dw_ns, read_byte_ns;
} sim_flash_times_t;

/* the datasheet's typical and slowest times (the CRC at the bootloader's reset clock, 16 MHz) */
sim_flash_times_t sim_flash_typical(void);
sim_flash_times_t sim_flash_slowest(void);

typedef struct sim_flash {
    uint8_t *mem;   /* size bytes */
    uint8_t *cell;  /* size / 8: each double word's SIM_DW_ state */
    uint32_t base, size, sector;
    sim_flash_times_t t;
    uint64_t now_ns;    /* the simulated clock */
    uint64_t cut_at_ns; /* the power goes then (UINT64_MAX: never) */
    uint32_t ops;       /* erases and double words programmed (or started) so far */
    uint32_t cut_in_op; /* the power goes a third into this one (counted from 1; 0: never) */
    bool off;           /* the power went, or the watchdog reset: every operation fails until power_up */
    uint64_t wdg_timeout_ns, wdg_kicked_ns; /* 0: the watchdog is not running */
    bool wdg_fired;
    uint32_t noise; /* what a torn cell holds: a fixed generator (the same tears every run) */
    uint32_t erases, programs, prog_errors, ecc_errors;
    /* each operation, as it starts and ends on the clock (or NULL): how tests find every instant to cut */
    void (*on_op)(void *user, uint64_t start_ns, uint64_t end_ns);
    void *op_user;
    /* each operation's time passing, in real time too (or NULL): the host bootloader's --wall-clock */
    void (*on_time)(void *user, uint64_t ns);
    /* bytes [off, off + n) of mem (and their double words' cells) changed (or NULL): where the host keeps
     * them in a file, written through before the operation returns */
    void (*on_change)(void *user, uint32_t off, uint32_t n);
    void *change_user;
} sim_flash_t;

/* mem and cell as the caller keeps them (memory, or a file's mapping); cell states from the bytes where
 * fresh (a double word of 0xFF erased, else written) */
void sim_flash_init(sim_flash_t *s, uint8_t *mem, uint8_t *cell, uint32_t base, uint32_t size, uint32_t sector,
                    sim_flash_times_t t, bool fresh);
/* the board's flash over s: erase, program, read and the watchdog's kick (the rest of fl as it was) */
void sim_flash_bind(sim_flash_t *s, boot_flash_t *fl);
/* the watchdog started: a reset reload * prescaler / lsi_hz seconds after the last kick */
void sim_flash_watchdog(sim_flash_t *s, uint32_t reload, uint32_t prescaler, uint32_t lsi_hz);
void sim_flash_kick(void *s);
/* power back (after a cut or a reset): no cut pending, the watchdog stopped, as at a reset */
void sim_flash_power_up(sim_flash_t *s);

#endif
