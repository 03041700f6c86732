/* flash_file.c - the host bootloader's flash over its files (flash_file.h). The flash is held in memory
 * and every change written through (pwrite) before the operation returns: it is in the file when the
 * process dies (a power cut), on any file system (a VM's 9p share takes no shared writable mapping). */
#define _GNU_SOURCE
#include "flash_file.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static bool all_out(int fd, const uint8_t *d, size_t n, off_t off)
{
    while (n) {
        const ssize_t w = pwrite(fd, d, n, off);
        if (w <= 0) {
            return false;
        }
        d += w;
        n -= (size_t)w;
        off += w;
    }
    return true;
}

static bool all_in(int fd, uint8_t *d, size_t n)
{
    for (off_t off = 0; n;) {
        const ssize_t r = pread(fd, d, n, off);
        if (r <= 0) {
            return false;
        }
        d += r;
        n -= (size_t)r;
        off += r;
    }
    return true;
}

/* path's file, private (it holds the bus key's slot), read into a buffer of size bytes; a new (empty) one
 * gets fill and *created */
static uint8_t *load(const char *path, size_t size, uint8_t fill, int *fd, bool *created, char *err, size_t n)
{
    struct stat st;
    *fd = open(path, O_RDWR | O_CREAT | O_CLOEXEC, 0600);
    if (*fd < 0 || fchmod(*fd, 0600) != 0 || fstat(*fd, &st) != 0) {
        snprintf(err, n, "cannot open the flash file '%s': %s", path, strerror(errno));
        return NULL;
    }
    *created = st.st_size == 0;
    if (!*created && st.st_size != (off_t)size) {
        snprintf(err, n, "'%s' is %lld bytes, not a %zu-byte flash: refused", path, (long long)st.st_size, size);
        return NULL;
    }
    uint8_t *m = malloc(size);
    if (!m) {
        snprintf(err, n, "no memory for the flash");
        return NULL;
    }
    memset(m, fill, size);
    if (*created ? !all_out(*fd, m, size, 0) : !all_in(*fd, m, size)) {
        snprintf(err, n, "cannot %s the flash file '%s': %s", *created ? "write" : "read", path, strerror(errno));
        free(m);
        return NULL;
    }
    return m;
}

/* a change written through: the bytes and their double words' states */
static void write_through(void *user, uint32_t off, uint32_t n)
{
    flash_file_t *ff = user;
    const uint32_t lo = off / 8u, hi = (off + n + 7u) / 8u;
    if (!all_out(ff->fd, ff->sim.mem + off, n, off) ||
        !all_out(ff->ecc_fd, ff->sim.cell + lo, hi - lo, lo)) {
        ff->write_failed = true; /* said by the caller: the flash file no longer holds what the board does */
    }
}

int flash_file_open(flash_file_t *ff, const char *path, const boot_flash_t *g, sim_flash_times_t t, char *err,
                    size_t n)
{
    bool new_part, new_ecc;
    ff->fd = ff->ecc_fd = -1;
    ff->write_failed = false;
    uint8_t *mem = load(path, g->size, 0xFF, &ff->fd, &new_part, err, n); /* a new part: erased */
    if (!mem) {
        return -1;
    }
    char ecc_path[4096];
    snprintf(ecc_path, sizeof ecc_path, "%s.ecc", path);
    if (new_part) {
        (void)unlink(ecc_path); /* a new part has no torn cells */
    }
    uint8_t *cell = load(ecc_path, g->size / 8u, SIM_DW_ERASED, &ff->ecc_fd, &new_ecc, err, n);
    if (!cell) {
        free(mem);
        return -1;
    }
    sim_flash_init(&ff->sim, mem, cell, g->base, g->size, g->sector, t, new_ecc);
    if (new_ecc && !new_part && !all_out(ff->ecc_fd, cell, g->size / 8u, 0)) {
        snprintf(err, n, "cannot write '%s': %s", ecc_path, strerror(errno));
        return -1;
    }
    ff->sim.on_change = write_through;
    ff->sim.change_user = ff;
    return 0;
}

void flash_file_close(flash_file_t *ff)
{
    free(ff->sim.mem);
    free(ff->sim.cell);
    ff->sim.mem = ff->sim.cell = NULL;
    if (ff->fd >= 0) {
        (void)close(ff->fd);
    }
    if (ff->ecc_fd >= 0) {
        (void)close(ff->ecc_fd);
    }
    ff->fd = ff->ecc_fd = -1;
}
