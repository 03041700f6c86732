/* tandem_hub: the loopback CAN hub as a standalone process. */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "tandem_hub.h"

static volatile sig_atomic_t g_stop;
static void on_signal(int s) { (void)s; g_stop = 1; }

int main(int argc, char **argv)
{
    const char *host = "127.0.0.1";
    int port = 29536;
    for (int i = 1; i < argc; ++i) {
        if (!strcmp(argv[i], "--port") && i + 1 < argc) {
            char *end = NULL;
            const long v = strtol(argv[++i], &end, 10);
            if (!*argv[i] || *end || v < 0 || v > 65535) {
                fprintf(stderr, "tandem_hub: --port takes 0-65535 (0: any free port), not '%s'\n", argv[i]);
                return 2;
            }
            port = (int)v;
        } else if (!strcmp(argv[i], "--host") && i + 1 < argc) {
            host = argv[++i];
        } else {
            fprintf(stdout, "usage: tandem_hub [--host 127.0.0.1] [--port 29536]\n"
                            "  A CAN bus for processes on this machine, speaking the socketcand protocol\n"
                            "  (python-can interface=socketcand, channel=can0).\n");
            return strcmp(argv[i], "--help") ? 2 : 0;
        }
    }
    char err[256];
    tandem_hub_t *h = tandem_hub_start(host, port, err, sizeof err);
    if (!h) {
        fprintf(stderr, "tandem_hub: %s\n", err);
        return 1;
    }
    printf("tandem_hub: listening on %s:%d\n", host, tandem_hub_port(h));
    fflush(stdout);
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    while (!g_stop) {
        pause();
    }
    printf("tandem_hub: stopped; %lu frames dropped for clients that did not keep up, %lu malformed elements, "
           "%lu clients closed for no rawmode in time\n",
           tandem_hub_dropped(h), tandem_hub_malformed(h), tandem_hub_timed_out(h));
    tandem_hub_stop(h);
    return 0;
}
