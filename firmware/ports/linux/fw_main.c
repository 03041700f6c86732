/* tandem_fw_<numeric>: the controller as a Linux process on a CAN bus. */
#include <errno.h>
#include <time.h>
#include <fcntl.h>
#include <stdbool.h>
#include <signal.h>
#include <sys/prctl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fw_app.h" /* the node, whose contract with a port (port.h) this honours */
#include "fw_params_file.h"
#include "tandem_key.h"
#include "tandem_bus.h"

#ifndef FW_NUMERIC_NAME
#define FW_NUMERIC_NAME "float"
#endif

static volatile sig_atomic_t g_stop;
static void on_stop(int sig)
{
    (void)sig;
    g_stop = 1;
}

/* what the app sends while it handles one frame (or its clock) goes out in
 * one write after it, in order: one wake-up of the hub and of the HIL per
 * cycle instead of one per frame */
#define HOST_BATCH 32

typedef struct {
    tandem_bus_t *bus;
    int trace_fd;
    int bus_dead;
    hal_can_frame_t batch[HOST_BATCH];
    int n_batch;
} host_t;

static void flush(host_t *h)
{
    if (h->n_batch > 0 && tandem_bus_send_many(h->bus, h->batch, h->n_batch) != 0) {
        h->bus_dead = 1;
    }
    h->n_batch = 0;
}

static void on_send(void *ctx, const hal_can_frame_t *f)
{
    host_t *h = ctx;
    if (h->n_batch == HOST_BATCH) {
        flush(h);
    }
    h->batch[h->n_batch++] = *f;
}

static void on_trace(void *ctx, const fw_trace_t *t)
{
    host_t *h = ctx;
    const char *p = (const char *)t;
    size_t n = sizeof *t;
    while (n) {
        ssize_t w = write(h->trace_fd, p, n);
        if (w < 0 && errno == EINTR) {
            continue;
        }
        if (w <= 0) {
            h->trace_fd = -1;
            return;
        }
        p += w;
        n -= (size_t)w;
    }
}

/* The bootloader that started this process (tandem_boot, TANDEM_BOOT_ARGV:
 * its command line, \x1f between words) takes the bus back: exec it with
 * --stay, so that it answers the programming session this node was asked for. */
static bool enter_boot(void *ctx)
{
    host_t *h = ctx;
    const char *env = getenv("TANDEM_BOOT_ARGV");
    if (!env || !*env) {
        return false;
    }
    static char buf[4096];
    static char *argv[64];
    if (strlen(env) >= sizeof buf) {
        return false;
    }
    strcpy(buf, env);
    int n = 0;
    for (char *w = buf; w && n < 62; ++n) {
        argv[n] = w;
        w = strchr(w, '\x1f');
        if (w) {
            *w++ = 0;
        }
    }
    /* --stay goes before --app: what follows --app is the application's */
    int app = n;
    for (int i = 0; i < n; ++i) {
        if (!strcmp(argv[i], "--app")) {
            app = i;
            break;
        }
    }
    memmove(argv + app + 1, argv + app, (size_t)(n - app) * sizeof argv[0]);
    argv[app] = "--stay";
    argv[n + 1] = NULL;
    flush(h); /* what the app said before it hands over (its reply to the request) */
    tandem_bus_close(h->bus);
    execvp(argv[0], argv);
    fprintf(stderr, "tandem_fw: cannot hand over to the bootloader %s: %s\n", argv[0], strerror(errno));
    exit(1); /* the bus is closed: nothing left to serve */
}

static void usage(FILE *o)
{
    fprintf(o,
            "usage: tandem_fw_%s --bus URL [--params FILE] [--key FILE | --no-key] [--session N] [--trace-fd N]\n"
            "  The Tandem controller (%s build) as a CAN node.\n"
            "  --bus URL       socketcan:IF | hub:HOST:PORT\n"
            "  --params FILE   'name value' lines (ctl.* and model.* of firmware/params/params.csv)\n"
            "  --key FILE      the bus key (32 hex digits, mode 600; default $TANDEM_KEY, else\n"
            "                  ~/.config/tandem/bus.key, made on first use): host commands are taken\n"
            "                  only with its MAC\n"
            "  --no-key        run without one: every host command is refused (NO_KEY)\n"
            "  --session N     the session every MAC covers (0..2147483647; default: drawn at random)\n"
            "  --trace-fd N    write the per-cycle trace (fw_trace_t records) to file descriptor N\n"
            "  --parent PID    end with process PID (a SIGTERM when it dies, however it dies)\n"
            "  Exits 0 when the bus closes or on SIGTERM/SIGINT, 2 on bad arguments or parameters,\n"
            "  1 when the bus cannot be opened.\n",
            FW_NUMERIC_NAME, FW_NUMERIC_NAME);
}

int main(int argc, char **argv)
{
    const char *url = NULL, *params = NULL, *key_path = NULL;
    int trace_fd = -1;
    long parent = 0;
    bool no_key = false;
    long long session = -1;
    for (int i = 1; i < argc; ++i) {
        if (!strcmp(argv[i], "--bus") && i + 1 < argc) {
            url = argv[++i];
        } else if (!strcmp(argv[i], "--params") && i + 1 < argc) {
            params = argv[++i];
        } else if (!strcmp(argv[i], "--key") && i + 1 < argc) {
            key_path = argv[++i]; /* the last of --key and --no-key counts (a bootloader appends the slot's) */
            no_key = false;
        } else if (!strcmp(argv[i], "--no-key")) {
            no_key = true;
            key_path = NULL;
        } else if (!strcmp(argv[i], "--session") && i + 1 < argc) {
            char *end;
            session = strtoll(argv[++i], &end, 10);
            if (*end || session < 0 || session > 0x7FFFFFFF) {
                fprintf(stderr, "tandem_fw: --session takes 0..2147483647, not '%s'\n", argv[i]);
                return 2;
            }
        } else if (!strcmp(argv[i], "--trace-fd") && i + 1 < argc) {
            trace_fd = atoi(argv[++i]);
        } else if (!strcmp(argv[i], "--parent") && i + 1 < argc) {
            parent = strtol(argv[++i], NULL, 10);
        } else if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) {
            usage(stdout);
            return 0;
        } else {
            fprintf(stderr, "tandem_fw: unknown argument '%s'\n", argv[i]);
            usage(stderr);
            return 2;
        }
    }
    if (!url) {
        usage(stderr);
        return 2;
    }
    signal(SIGPIPE, SIG_IGN);
    struct sigaction sa = {.sa_handler = on_stop}; /* no SA_RESTART: a blocking wait returns */
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);
    if (parent > 0) {
        /* the HIL that started us: when it dies (a SIGKILL too) the kernel sends SIGTERM; if it is
         * already gone (we were reparented before the request took), stop now */
        prctl(PR_SET_PDEATHSIG, SIGTERM);
        if (getppid() != (pid_t)parent) {
            return 0;
        }
    }
    static ctl_params_t p;
    ctl_params_defaults(&p);
    char err[512];
    if (params && fw_params_load(params, &p, err, sizeof err) != 0) {
        fprintf(stderr, "tandem_fw: %s\n", err);
        return 2;
    }
    static uint8_t key[TANDEM_KEY_BYTES];
    char path[4096];
    /* the default key file is made on first use (as the HIL does); one given by name must be there */
    if (!no_key && (tandem_key_path(key_path, path, sizeof path) != 0 ||
                    tandem_key_load(path, key_path == NULL, key, err, sizeof err) != 0)) {
        fprintf(stderr, "tandem_fw: %s (--no-key to run without one)\n",
                tandem_key_path(key_path, path, sizeof path) != 0 ? "no home for the bus key: give --key FILE" : err);
        return 2;
    }
    int handed = -1; /* a key handed over as /proc/self/fd/N (tandem_boot's slot): closed once read */
    if (key_path && sscanf(key_path, "/proc/self/fd/%d", &handed) == 1 && handed > 2) {
        close(handed);
    }
    host_t h = {.trace_fd = trace_fd};
    h.bus = tandem_bus_open(url, err, sizeof err);
    if (!h.bus) {
        fprintf(stderr, "tandem_fw: %s\n", err);
        return 1;
    }
    static fw_app_t app;
    fw_hooks_t hooks = {.send = on_send, .trace = trace_fd >= 0 ? on_trace : NULL, .ctx = &h, .enter_boot = enter_boot,
                        .key = no_key ? NULL : key,
                        .session = session >= 0 ? (uint32_t)session : tandem_key_session()};
    fw_app_init(&app, &hooks, &p);
    flush(&h);
    memset(key, 0, sizeof key); /* the node holds its expanded copy */
    /* started by tandem_boot: it waits for a byte once this node has run a second, as a board's bootloader
     * counts the start until the node clears its count (ports/cortexm/main.c); not passed on by an exec */
    int up_fd = -1;
    const char *up_env = getenv("TANDEM_BOOT_UP_FD");
    if (up_env && sscanf(up_env, "%d", &up_fd) == 1 && up_fd > 2 && fcntl(up_fd, F_SETFD, FD_CLOEXEC) == 0) {
        unsetenv("TANDEM_BOOT_UP_FD");
    } else {
        up_fd = -1;
    }
    struct timespec started;
    clock_gettime(CLOCK_MONOTONIC, &started);
    long long next_clock_ms = FW_HB_CLOCK_MS; /* the node's own clock (port.h fw_app_clock), from the start */
    while (!g_stop) {
        hal_can_frame_t f;
        struct timespec t;
        clock_gettime(CLOCK_MONOTONIC, &t);
        const long long now_ms = (t.tv_sec - started.tv_sec) * 1000LL + (t.tv_nsec - started.tv_nsec) / 1000000;
        if (now_ms >= next_clock_ms) {
            fw_app_clock(&app);
            flush(&h);
            next_clock_ms += FW_HB_CLOCK_MS;
            if (next_clock_ms <= now_ms) { /* a stall (a stopped process): on from now, no burst */
                next_clock_ms = now_ms + FW_HB_CLOCK_MS;
            }
        }
        int r = tandem_bus_recv(h.bus, &f, (int)(next_clock_ms - now_ms));
        if (up_fd >= 0) {
            if (now_ms >= 1000) {
                (void)!write(up_fd, "u", 1);
                close(up_fd);
                up_fd = -1;
            }
        }
        if (r < 0 || h.bus_dead) {
            break;
        }
        if (r == 1) {
            fw_app_on_frame(&app, &f);
            flush(&h);
        }
    }
    tandem_bus_close(h.bus);
    return 0;
}
