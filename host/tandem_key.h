/* tandem_key.h - the bus key on a host (tandem_mac.h): one file of 32 hex
 * digits, readable by its owner alone. Where it is: the path given, else
 * $TANDEM_KEY, else $XDG_CONFIG_HOME/tandem/bus.key, else
 * ~/.config/tandem/bus.key. The HIL creates it on first use (from the
 * system's random source); every Tandem tool reads the same file
 * (tools/tandem_tools/key.py), and a board is provisioned with it over UDS
 * (docs/protocol.md "Authenticated host traffic"). The key itself is never
 * printed or logged. */
#ifndef TANDEM_KEY_H
#define TANDEM_KEY_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define TANDEM_KEY_BYTES 16

/* The key file's path: `given` if not NULL or empty, else the defaults above. 0, or -1 (no home to put it in). */
int tandem_key_path(const char *given, char *out, size_t outlen);

/* Read the key at `path` into key; with `create`, a missing file is made first (0600, in a directory made
 * 0700 if need be; two processes creating it at once end with one key). 0, or -1 with the reason in err
 * (the path named, never the key). */
int tandem_key_load(const char *path, bool create, uint8_t key[TANDEM_KEY_BYTES], char *err, size_t errlen);

/* A session number for a controller's start (port.h): 31 bits from the system's random source. */
uint32_t tandem_key_session(void);

#ifdef __cplusplus
}
#endif

#endif
