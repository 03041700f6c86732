/* flash_file.c - the host bootloader's flash over its files (flash_file.h). */
#define _GNU_SOURCE
#include "flash_file.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

/* path's file, private (it holds the bus key's slot), mapped shared: each change is in the file at once and
 * stays when the process dies (a power cut); *created when it was empty */
static uint8_t *map(const char *path, size_t size, int *fd, bool *created, char *err, size_t n)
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
    if (*created && ftruncate(*fd, (off_t)size) != 0) {
        snprintf(err, n, "cannot write the flash file '%s': %s", path, strerror(errno));
        return NULL;
    }
    void *m = mmap(NULL, size, PROT_READ | PROT_WRITE, MAP_SHARED, *fd, 0);
    if (m == MAP_FAILED) {
        snprintf(err, n, "cannot map the flash file '%s': %s", path, strerror(errno));
        return NULL;
    }
    return m;
}

int flash_file_open(flash_file_t *ff, const char *path, const boot_flash_t *g, sim_flash_times_t t, char *err,
                    size_t n)
{
    bool new_part, new_ecc;
    ff->fd = ff->ecc_fd = -1;
    uint8_t *mem = map(path, g->size, &ff->fd, &new_part, err, n);
    if (!mem) {
        return -1;
    }
    if (new_part) {
        memset(mem, 0xFF, g->size); /* a new part: erased */
    }
    char ecc_path[4096];
    snprintf(ecc_path, sizeof ecc_path, "%s.ecc", path);
    if (new_part) {
        (void)unlink(ecc_path); /* a new part has no torn cells */
    }
    uint8_t *cell = map(ecc_path, g->size / 8u, &ff->ecc_fd, &new_ecc, err, n);
    if (!cell) {
        return -1;
    }
    sim_flash_init(&ff->sim, mem, cell, g->base, g->size, g->sector, t, new_ecc);
    return 0;
}

void flash_file_close(flash_file_t *ff)
{
    if (ff->sim.mem) {
        (void)munmap(ff->sim.mem, ff->sim.size);
        (void)munmap(ff->sim.cell, ff->sim.size / 8u);
    }
    if (ff->fd >= 0) {
        (void)close(ff->fd);
    }
    if (ff->ecc_fd >= 0) {
        (void)close(ff->ecc_fd);
    }
}
