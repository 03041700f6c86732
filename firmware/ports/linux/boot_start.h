/* boot_start.h - the host bootloader's start of the application it boots (boot_main.c), with the board's
 * watchdog standing by: a board's bootloader jumps with its watchdog running and counts the start until
 * the node says it is up (boot.h's boot_try_start); here the application runs as a child process, told by
 * TANDEM_BOOT_UP_FD where to say so (a byte, once it has run a second: fw_main.c). */
#ifndef BOOT_START_H
#define BOOT_START_H

#include <stdbool.h>
#include <stddef.h>

/* Run argv. true: it came up (or handed the bus back to a bootloader it exec'd), and has ended: *status is
 * what the board's process ends with. false: it did not come up within up_within_s (it was killed: the
 * watchdog's reset) or ended before it did: why says which. */
bool boot_start_app(char *const argv[], double up_within_s, int *status, char *why, size_t n);

#endif
