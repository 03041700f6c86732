/* semihost.h - ARM semihosting (the debugger's file and exit calls; QEMU's with -semihosting): how the
 * images for QEMU's mps2-an386 read what a board would hold in flash (the bus key) and write what a bench
 * would measure (cycle costs). Never in a board's image: on silicon without a debugger, bkpt faults. */
#ifndef SEMIHOST_H
#define SEMIHOST_H

#include <stdint.h>

enum { SYS_OPEN = 0x01, SYS_CLOSE = 0x02, SYS_WRITE0 = 0x04, SYS_WRITE = 0x05, SYS_READ = 0x06, SYS_EXIT = 0x18 };
enum { MODE_RB = 1, MODE_WB = 5 };
enum { EXIT_OK = 0x20026, EXIT_ERROR = 0x20023 }; /* ApplicationExit, RunTimeErrorUnknown */

static inline int32_t semihost(uint32_t op, const void *arg)
{
    register uint32_t r0 __asm("r0") = op;
    register const void *r1 __asm("r1") = arg;
    __asm volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return (int32_t)r0;
}

/* a file in the directory QEMU runs in: its handle, or -1 */
static inline int32_t sh_open(const char *name, uint32_t mode)
{
    uint32_t n = 0;
    while (name[n]) {
        ++n;
    }
    const uint32_t a[3] = {(uint32_t)(uintptr_t)name, mode, n};
    return semihost(SYS_OPEN, a);
}

/* 0 when all n bytes were read (SYS_READ returns the bytes not read) */
static inline int sh_read(int32_t fd, void *buf, uint32_t n)
{
    const uint32_t a[3] = {(uint32_t)fd, (uint32_t)(uintptr_t)buf, n};
    return semihost(SYS_READ, a) == 0 ? 0 : -1;
}

static inline int sh_write(int32_t fd, const void *buf, uint32_t n)
{
    const uint32_t a[3] = {(uint32_t)fd, (uint32_t)(uintptr_t)buf, n};
    return n == 0 || semihost(SYS_WRITE, a) == 0 ? 0 : -1;
}

static inline void sh_close(int32_t fd) { semihost(SYS_CLOSE, (const uint32_t[]){(uint32_t)fd}); }

#endif
