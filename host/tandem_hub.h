/* tandem_hub.h - the loopback CAN hub: a TCP server speaking the socketcand
 * rawmode protocol. Every frame a client sends reaches every other client in
 * rawmode, in the order the hub read them; a sender never hears itself (as
 * with SocketCAN's default). A client that does not keep up loses frames
 * (counted; whole elements only, never a piece of one) rather than stalling
 * the bus: writes never block, each client has a 256 KiB queue. It serves
 * 128 clients; one more is told so and closed, and a client not in rawmode
 * 3 s after connecting is told so and closed (idle sockets hold no slot). */
#ifndef TANDEM_HUB_H
#define TANDEM_HUB_H

#ifdef __cplusplus
extern "C" {
#endif

typedef struct tandem_hub tandem_hub_t;

/* Listen on host:port (port 0 picks a free one) and serve in a thread. */
tandem_hub_t *tandem_hub_start(const char *host, int port, char *err, unsigned long errlen);
/* The same, where a client must open the bus by the name token (socketcand's
 * "< open token >"; python-can: channel=token) or is answered an error and
 * closed at the handshake deadline; NULL: any name. */
tandem_hub_t *tandem_hub_start_token(const char *host, int port, const char *token, char *err, unsigned long errlen);
/* The port it listens on. */
int tandem_hub_port(const tandem_hub_t *h);
/* Frames dropped because a client's socket was full; malformed elements. */
unsigned long tandem_hub_dropped(const tandem_hub_t *h);
unsigned long tandem_hub_malformed(const tandem_hub_t *h);
/* Clients closed for not reaching rawmode in time. */
unsigned long tandem_hub_timed_out(const tandem_hub_t *h);
/* clients closed because they stopped reading (nothing read for 3 s with a full queue) or made room for a new one */
unsigned long tandem_hub_stalled(const tandem_hub_t *h);
/* From now on the caller serves the hub, in its own thread: its thread stops
 * (what it had read is served), and each tandem_hub_pump takes one turn,
 * waiting up to max_ms (0: only what is there) for a client to send. A
 * lock-step run saves the hub thread's wake-ups on each frame's way (two of
 * a cycle's four); between pumps nobody is served. */
void tandem_hub_take(tandem_hub_t *h);
void tandem_hub_pump(tandem_hub_t *h, int max_ms);
/* Stop serving, close every client, free. */
void tandem_hub_stop(tandem_hub_t *h);

#ifdef __cplusplus
}
#endif

#endif
