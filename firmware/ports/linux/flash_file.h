/* flash_file.h - the host bootloader's flash (boot_main.c): the STM32G474's as silicon behaves
 * (ports/sim/sim_flash.h) over two files that outlive the process as a board's flash outlives its power:
 * FILE, the flash's bytes, and FILE.ecc, each double word's state (erased, written, torn), each change
 * written through before the operation returns. A new FILE is
 * a new part, erased; a FILE without FILE.ecc (an older host flash, a copy) has its states from its bytes. */
#ifndef FLASH_FILE_H
#define FLASH_FILE_H

#include <stddef.h>

#include "sim_flash.h"

typedef struct {
    int fd, ecc_fd;
    sim_flash_t sim;
    bool write_failed; /* a change could not be written through (a full disk): the files are behind */
} flash_file_t;

/* 0, or -1 with the reason in err (the file cannot be opened, created or mapped, or is not size bytes) */
int flash_file_open(flash_file_t *ff, const char *path, const boot_flash_t *geometry, sim_flash_times_t t,
                    char *err, size_t n);
void flash_file_close(flash_file_t *ff);

#endif
