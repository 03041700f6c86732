/* tandem_bus.h - host CAN transports behind one handle, chosen by URL:
 *   socketcan:IF       SocketCAN raw socket on interface IF (vcan0, can0)
 *   hub:HOST:PORT      the loopback hub, socketcand ASCII protocol (rawmode)
 *   inproc:NAME        an in-memory bus shared by handles of the same NAME in
 *                      this process (unit tests only)
 */
#ifndef TANDEM_BUS_H
#define TANDEM_BUS_H

#include <stddef.h>

#include "hal_can.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct tandem_bus tandem_bus_t;

/* Open a bus by URL; NULL with a message in err when it cannot. */
tandem_bus_t *tandem_bus_open(const char *url, char *err, size_t errlen);
/* Send one frame; 0 on success, -1 when the bus is gone. */
int tandem_bus_send(tandem_bus_t *b, const hal_can_frame_t *f);
/* Send n frames in order (on the hub: one write); 0 on success, -1 when the bus is gone. */
int tandem_bus_send_many(tandem_bus_t *b, const hal_can_frame_t *f, int n);
/* Wait up to timeout_ms (-1 forever) for a frame: 1 got one, 0 timed out (or a
 * signal arrived), -1 bus gone. */
int tandem_bus_recv(tandem_bus_t *b, hal_can_frame_t *f, int timeout_ms);
/* The same to the microsecond (-1 forever), for a wait to a deadline inside a millisecond. */
int tandem_bus_recv_us(tandem_bus_t *b, hal_can_frame_t *f, long timeout_us);
/* Close and free. */
void tandem_bus_close(tandem_bus_t *b);

/* Frames the socketcand parser could not read (malformed lines), for tests. */
unsigned long tandem_bus_bad_lines(const tandem_bus_t *b);

#ifdef __cplusplus
}
#endif

#endif
