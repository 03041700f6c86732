/* sim_flash.c - the STM32G474's flash as silicon behaves (sim_flash.h). */
#include "sim_flash.h"

#include <string.h>

#include "g474_silicon.h"

#define DW 8u

sim_flash_times_t sim_flash_typical(void)
{
    return (sim_flash_times_t){G474_ERASE_PAGE_US_TYP * 1000ull, G474_PROGRAM_DW_NS_TYP, G474_CRC_BYTE_NS_16MHZ};
}

sim_flash_times_t sim_flash_slowest(void)
{
    return (sim_flash_times_t){G474_ERASE_PAGE_US_MAX * 1000ull, G474_PROGRAM_DW_NS_MAX, G474_CRC_BYTE_NS_16MHZ};
}

void sim_flash_init(sim_flash_t *s, uint8_t *mem, uint8_t *cell, uint32_t base, uint32_t size, uint32_t sector,
                    sim_flash_times_t t, bool fresh)
{
    *s = (sim_flash_t){.mem = mem, .cell = cell, .base = base, .size = size, .sector = sector, .t = t,
                       .cut_at_ns = UINT64_MAX, .noise = 0x2545F491u};
    for (uint32_t k = 0; fresh && k < size / DW; ++k) {
        static const uint8_t ones[DW] = {0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF};
        cell[k] = memcmp(mem + DW * k, ones, DW) == 0 ? SIM_DW_ERASED : SIM_DW_WRITTEN;
    }
}

static uint32_t noise(sim_flash_t *s)
{
    s->noise ^= s->noise << 13;
    s->noise ^= s->noise >> 17;
    s->noise ^= s->noise << 5;
    return s->noise;
}

static void changed(sim_flash_t *s, uint32_t off, uint32_t n)
{
    if (s->on_change && n) {
        s->on_change(s->change_user, off, n);
    }
}

/* a double word left between states: noise, its ECC failing */
static void tear(sim_flash_t *s, uint32_t k)
{
    for (uint32_t i = 0; i < DW; ++i) {
        s->mem[DW * k + i] = (uint8_t)noise(s);
    }
    s->cell[k] = SIM_DW_TORN;
}

/* The operation (an erase or a programming: op; else a read) that takes dur from now: the instant it is stopped (a cut, the watchdog's reset), or
 * UINT64_MAX when it completes. The clock moves on either way. */
static uint64_t run_for(sim_flash_t *s, uint64_t dur, bool op)
{
    const uint64_t start = s->now_ns;
    uint64_t stop = s->cut_at_ns;
    bool dog = false;
    if (s->wdg_timeout_ns && s->wdg_kicked_ns + s->wdg_timeout_ns < stop) {
        stop = s->wdg_kicked_ns + s->wdg_timeout_ns;
        dog = true;
    }
    if (op && ++s->ops == s->cut_in_op && start + dur / 3u < stop) {
        stop = start + dur / 3u;
        dog = false;
    }
    if (stop < start) {
        stop = start;
    }
    const bool cut = start + dur > stop;
    s->now_ns = cut ? stop : start + dur;
    if (op && s->on_op) {
        s->on_op(s->op_user, start, start + dur);
    }
    if (op && s->on_time) {
        s->on_time(s->op_user, s->now_ns - start);
    }
    if (!cut) {
        return UINT64_MAX;
    }
    s->off = true;
    s->wdg_fired = dog;
    return stop;
}

/* an operation that would start at or after the power went: it never starts, nothing changes */
static bool never_starts(sim_flash_t *s)
{
    const bool dog = s->wdg_timeout_ns && s->wdg_kicked_ns + s->wdg_timeout_ns <= s->now_ns;
    if (s->cut_at_ns <= s->now_ns || dog) {
        s->off = true;
        s->wdg_fired = dog;
    }
    return s->off;
}

static bool inside(const sim_flash_t *s, uint32_t addr, uint32_t n)
{
    return addr >= s->base && n <= s->size && addr - s->base <= s->size - n;
}

static int sim_erase(void *ctx, uint32_t addr)
{
    sim_flash_t *s = ctx;
    if (never_starts(s) || !inside(s, addr, s->sector) || (addr - s->base) % s->sector) {
        return -1;
    }
    ++s->erases;
    const uint64_t start = s->now_ns, stop = run_for(s, s->t.erase_page_ns, true);
    const uint32_t first = (addr - s->base) / DW, n = s->sector / DW;
    /* cut inside: the double words up to where it got erased, that one torn, the rest as they were */
    const uint32_t done = stop == UINT64_MAX ? n
                                             : (uint32_t)((stop - start) * n / (s->t.erase_page_ns ? s->t.erase_page_ns : 1));
    for (uint32_t k = 0; k < done && k < n; ++k) {
        memset(s->mem + DW * (first + k), 0xFF, DW);
        s->cell[first + k] = SIM_DW_ERASED;
    }
    if (stop != UINT64_MAX) {
        tear(s, first + (done < n ? done : n - 1u));
    }
    changed(s, DW * first, s->sector);
    return stop != UINT64_MAX ? -1 : 0;
}

static int sim_program(void *ctx, uint32_t addr, const uint8_t *d, uint32_t n)
{
    sim_flash_t *s = ctx;
    if (never_starts(s) || !inside(s, addr, n) || (addr - s->base) % DW) {
        return -1;
    }
    for (uint32_t at = 0; at < n; at += DW) {
        uint8_t w[DW];
        memset(w, 0xFF, DW); /* a partial last double word: padded, as g474_flash.c does */
        memcpy(w, d + at, n - at < DW ? n - at : DW);
        const uint32_t k = (addr - s->base + at) / DW;
        static const uint8_t zeros[DW] = {0};
        if (s->cell[k] != SIM_DW_ERASED && memcmp(w, zeros, DW) != 0) {
            ++s->prog_errors; /* PROGERR: not erased; nothing written */
            changed(s, addr - s->base, at);
            return -1;
        }
        if (never_starts(s)) {
            changed(s, addr - s->base, at);
            return -1;
        }
        ++s->programs;
        if (run_for(s, s->t.program_dw_ns, true) != UINT64_MAX) {
            tear(s, k);
            changed(s, addr - s->base, at + DW);
            return -1;
        }
        memcpy(s->mem + DW * k, w, DW);
        s->cell[k] = SIM_DW_WRITTEN;
    }
    changed(s, addr - s->base, (n + DW - 1u) / DW * DW);
    return 0;
}

static int sim_read(void *ctx, uint32_t addr, uint8_t *d, uint32_t n)
{
    sim_flash_t *s = ctx;
    if (never_starts(s) || !inside(s, addr, n) || n == 0) {
        return -1;
    }
    if (run_for(s, s->t.read_byte_ns * n, false) != UINT64_MAX) {
        return -1;
    }
    const uint32_t lo = (addr - s->base) / DW, hi = (addr - s->base + n - 1u) / DW;
    for (uint32_t k = lo; k <= hi; ++k) {
        if (s->cell[k] == SIM_DW_TORN) {
            ++s->ecc_errors; /* ECCD: two or more bits wrong */
            return -1;
        }
    }
    memcpy(d, s->mem + (addr - s->base), n);
    return 0;
}

void sim_flash_kick(void *ctx)
{
    sim_flash_t *s = ctx;
    if (!s->off) {
        s->wdg_kicked_ns = s->now_ns;
    }
}

void sim_flash_bind(sim_flash_t *s, boot_flash_t *fl)
{
    fl->erase = sim_erase;
    fl->program = sim_program;
    fl->read = sim_read;
    fl->kick = sim_flash_kick;
    fl->ctx = s;
}

void sim_flash_watchdog(sim_flash_t *s, uint32_t reload, uint32_t prescaler, uint32_t lsi_hz)
{
    s->wdg_timeout_ns = (uint64_t)reload * prescaler * 1000000000ull / lsi_hz;
    s->wdg_kicked_ns = s->now_ns;
    s->wdg_fired = false;
}

void sim_flash_power_up(sim_flash_t *s)
{
    s->off = false;
    s->cut_at_ns = UINT64_MAX;
    s->wdg_timeout_ns = 0;
    s->wdg_fired = false;
}
