/* tandem_hub: the loopback CAN hub as a standalone process. */
#include <sched.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "tandem_hub.h"
#include "tandem_exit.h"

static volatile sig_atomic_t g_stop;
static void on_signal(int s) { (void)s; g_stop = 1; }

int main(int argc, char **argv)
{
    const char *host = "127.0.0.1", *token = NULL;
    int port = 29536;
    for (int i = 1; i < argc; ++i) {
        if (!strcmp(argv[i], "--port") && i + 1 < argc) {
            char *end = NULL;
            const long v = strtol(argv[++i], &end, 10);
            if (!*argv[i] || *end || v < 0 || v > 65535) {
                fprintf(stderr, "tandem_hub: --port takes 0-65535 (0: any free port), not '%s'\n", argv[i]);
                return TANDEM_EXIT_BAD_INPUT;
            }
            port = (int)v;
        } else if (!strcmp(argv[i], "--host") && i + 1 < argc) {
            host = argv[++i];
        } else if (!strcmp(argv[i], "--token") && i + 1 < argc) {
            token = argv[++i];
            if (strlen(token) < 12 || strlen(token) > 63 || strpbrk(token, " <>@")) {
                fprintf(stderr, "tandem_hub: --token takes 12-63 characters without spaces, '@' or angle brackets "
                                "(a short one is guessed in seconds)\n");
                return TANDEM_EXIT_BAD_INPUT;
            }
        } else if (strcmp(argv[i], "--help") && strcmp(argv[i], "-h")) {
            fprintf(stderr, "tandem_hub: unknown option '%s' or a missing value (--help tells more)\n", argv[i]);
            return TANDEM_EXIT_BAD_INPUT;
        } else {
            fprintf(stdout, "usage: tandem_hub [--host 127.0.0.1] [--port 29536] [--token T]\n"
                            "  A CAN bus for processes on this machine, speaking the socketcand protocol\n"
                            "  (python-can interface=socketcand, channel=can0). Bound to another address than\n"
                            "  loopback (127.0.0.0/8) it needs --token T, and a client opens the bus by that\n"
                            "  name (channel=T; Tandem's tools: --bus hub:T@HOST:PORT): anyone who can reach\n"
                            "  the port could otherwise command the controller and the drives. The token\n"
                            "  travels in clear: it keeps strangers off a lab network, it is no secret on an\n"
                            "  untrusted one (the bus key, docs/protocol.md, is what protects commands).\n"
                            "  A wrong token closes the connection a second later; a client that stops\n"
                            "  reading (nothing read for 3 s with its queue full) is closed, its slot freed.\n");
            return TANDEM_EXIT_OK;
        }
    }
    if (strncmp(host, "127.", 4) != 0 && !token) {
        fprintf(stderr, "tandem_hub: --host %s is not a loopback address: give --token T as well (clients then open "
                        "the bus T: python-can channel=T)\n", host);
        return TANDEM_EXIT_BAD_INPUT;
    }
    /* a bus is as fast as its wire: the hub's thread (started next, inheriting it) takes a real-time class
     * where the system permits, so that a busy machine delays frames no more than it must */
    struct sched_param sp = {.sched_priority = 20};
    const int rt = sched_setscheduler(0, SCHED_FIFO, &sp) == 0;
    char err[256];
    tandem_hub_t *h = tandem_hub_start_token(host, port, token, err, sizeof err);
    if (!h) {
        fprintf(stderr, "tandem_hub: %s\n", err);
        return TANDEM_EXIT_FAILED;
    }
    printf("tandem_hub: listening on %s:%d\n", host, tandem_hub_port(h));
    if (!rt) {
        fprintf(stderr, "tandem_hub: at an ordinary priority (a real-time class is not permitted here)\n");
    }
    fflush(stdout);
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    while (!g_stop) {
        pause();
    }
    printf("tandem_hub: stopped; %lu frames dropped for clients that did not keep up, %lu malformed elements, "
           "%lu clients closed for no rawmode in time, %lu for not reading\n",
           tandem_hub_dropped(h), tandem_hub_malformed(h), tandem_hub_timed_out(h), tandem_hub_stalled(h));
    tandem_hub_stop(h);
    return TANDEM_EXIT_OK;
}
