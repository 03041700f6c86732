/* socketcand_text.h - the socketcand rawmode text elements Tandem speaks:
 *   client -> server: "< send ID DLC B0 B1 ... >"  (hex, bytes space separated)
 *   server -> client: "< frame ID SEC.USEC HEXBYTES >"
 */
#ifndef SOCKETCAND_TEXT_H
#define SOCKETCAND_TEXT_H

#include <stddef.h>

#include "hal_can.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The element text from its first non-blank character on (blanks: space, CR,
 * LF, the separators socketcand peers put between elements). */
const char *socketcand_skip_blank(const char *s);

/* "< send 181 8 1 2 ... >" into out; returns its length. */
int socketcand_format_send(char *out, size_t n, const hal_can_frame_t *f);
/* "< frame 181 12.000345 0102... >" into out; returns its length. */
int socketcand_format_frame(char *out, size_t n, const hal_can_frame_t *f, long sec, long usec);
/* Parse one "< frame ... >" element (len bytes); 1 on success. */
int socketcand_parse_frame(const char *el, size_t len, hal_can_frame_t *f);
/* The value of one hex digit, -1 for any other character (also for the
 * candump text captures the calibration reads). */
int socketcand_hex_digit(char c);
/* Parse one "< send ... >" element; 1 on success. */
int socketcand_parse_send(const char *el, size_t len, hal_can_frame_t *f);

#ifdef __cplusplus
}
#endif

#endif
