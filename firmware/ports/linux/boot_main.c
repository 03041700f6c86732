/* tandem_boot: the bootloader (firmware/boot) as a Linux process on a CAN bus,
 * on a file that behaves as the board's flash as its silicon does (flash_file.h,
 * ports/sim/sim_flash.h): erases and programming take the datasheet's time on
 * a simulated clock, a double word programs once after an erase, a power cut
 * (--cut-in-op, or killing the process) can fall inside an operation and
 * leave a torn double word that fails its ECC, and the watchdog runs on the
 * same clock. Every change is in the file before the frame that caused it is
 * answered.
 *
 * A host cannot run the Cortex-M image it holds: when the image checks, this
 * process runs the command after --app (the controller's Linux build stands
 * for the image) as its child and waits for it to say it is up, as a
 * board's bootloader counts a start until the node confirms it
 * (boot_start.h); with TANDEM_BOOT_ARGV telling the application how to hand
 * the bus back (a UDS 10 02 to it, fw_diag.c). */
#define _GNU_SOURCE
#include <errno.h>
#include <stdbool.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "boot.h"
#include "boot_start.h"
#include "flash_file.h"
#include "g474_layout.h"
#include "g474_silicon.h" /* the board this host bootloader stands in for */
#include "tandem_bus.h"
#include "tandem_key.h"
#include "tandem_proto.h"

/* a SecurityAccess seed: the system's random source */
static uint32_t f_random(void *ctx)
{
    (void)ctx;
    return tandem_key_session();
}

/* the provisioned bus key handed to the application as a board's reads its slot: a private memory file
 * (mode 600, gone with the process) named by --key /proc/self/fd/N; NULL where none is provisioned */
static const char *key_for_app(const boot_flash_t *fl, char *arg, size_t n)
{
    uint8_t k[BOOT_KEY_LEN];
    if (!boot_key_read(fl, k)) {
        return NULL;
    }
    char text[2 * BOOT_KEY_LEN + 2];
    for (unsigned i = 0; i < BOOT_KEY_LEN; ++i) {
        snprintf(text + 2 * i, 3, "%02x", k[i]);
    }
    text[2 * BOOT_KEY_LEN] = '\n';
    const int fd = memfd_create("tandem_bus_key", 0);
    const bool ok = fd >= 0 && fchmod(fd, 0600) == 0 &&
                    write(fd, text, 2 * BOOT_KEY_LEN + 1) == (ssize_t)(2 * BOOT_KEY_LEN + 1);
    memset(k, 0, sizeof k);
    memset(text, 0, sizeof text);
    if (!ok) {
        return NULL;
    }
    snprintf(arg, n, "/proc/self/fd/%d", fd);
    return arg;
}

/* --wall-clock: an operation's time passes in real time too, as it would on a board */
static void sleep_for(void *user, uint64_t ns)
{
    (void)user;
    struct timespec ts = {(time_t)(ns / 1000000000u), (long)(ns % 1000000000u)};
    while (nanosleep(&ts, &ts) != 0 && errno == EINTR) {
    }
}

static tandem_bus_t *g_bus;
static int g_bus_dead;

/* --loss N: each frame, either way, lost with probability N/1000; a fixed generator (xorshift32), so a
 * tester that sends the same frames loses the same ones every run */
static long g_loss_pm;
static bool lost_on_the_bus(void)
{
    static uint32_t x = 0x9E3779B9u;
    if (g_loss_pm <= 0) {
        return false;
    }
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    return x % 1000u < (uint32_t)g_loss_pm;
}

/* the board's flash (its power: a board whose power went sends nothing more) */
static const sim_flash_t *g_sim;

static void on_send(void *ctx, const hal_can_frame_t *f)
{
    (void)ctx;
    if ((g_sim && g_sim->off) || lost_on_the_bus()) {
        return;
    }
    if (tandem_bus_send(g_bus, f) != 0) {
        g_bus_dead = 1;
    }
}

static void usage(FILE *o)
{
    fprintf(o, "usage: tandem_boot --flash FILE --bus URL [--stay] [--die-after-frames N] [--lose-frame N]\n"
               "                   [--loss N] [--flash-times typ|max] [--wall-clock] [--cut-in-op N]\n"
               "                   [--lsi-hz F] [--up-within S] [--app PROGRAM ARGS...]\n"
               "  The Tandem bootloader (UDS over ISO-TP, docs/bootloader.md) on a file that behaves as the\n"
               "  STM32G474's flash (512 KiB in 2 KiB pages; created erased if missing; FILE.ecc beside it\n"
               "  holds which double words a power cut tore).\n"
               "  --bus URL              socketcan:IF | hub:HOST:PORT\n"
               "  --stay                 stay in the bootloader and answer the programming session\n"
               "                         (how the application hands over on a UDS 10 02)\n"
               "  --die-after-frames N   exit at once after the N-th request frame (a power cut; for tests)\n"
               "  --lose-frame N         never take the N-th request frame (lost on the bus; for tests)\n"
               "  --loss N               lose N in 1000 frames, requests and answers (a noisy bus; the same\n"
               "                         frames every run; for tests)\n"
               "  --flash-times typ|max  the datasheet's typical or slowest erase and programming times\n"
               "                         (default typ: 22.0 ms a page, 81.7 us a double word)\n"
               "  --wall-clock           erases and programming also take their time in real time, as on a\n"
               "                         board (else only on the flash's simulated clock)\n"
               "  --cut-in-op N          the power goes a third of the way into the N-th erase or double\n"
               "                         word's programming since the start (a torn page or double word);\n"
               "                         exits 9 (for tests)\n"
               "  --lsi-hz F             the watchdog's LSI clock, 29500 to 34000 Hz (default 34000: the\n"
               "                         500 ms watchdog at its shortest, 470 ms)\n"
               "  --up-within S          the application must say it is up (TANDEM_BOOT_UP_FD) within S\n"
               "                         seconds of its start, else the watchdog resets the board; after 3\n"
               "                         such starts the bootloader stays (default 5)\n"
               "  --app PROGRAM ARGS...  what runs when the image checks (the rest of the line)\n"
               "  Exits 2 on bad arguments or an unusable flash file, 1 when the bus cannot be opened or goes.\n");
}

/* a whole number >= min from an option's value; false (said) when it is not one */
static bool count_arg(const char *opt, const char *text, long min, long *out)
{
    char *end;
    *out = strtol(text, &end, 10);
    if (!*text || *end || *out < min) {
        fprintf(stderr, "tandem_boot: %s needs a whole number from %ld, got '%s'\n", opt, min, text);
        return false;
    }
    return true;
}

/* the application's command line: PROGRAM ARGS... after --app, with the slot's key where one is
 * provisioned; and how it comes back here (TANDEM_BOOT_ARGV: this command line, which it runs with --stay) */
static char **app_command(const boot_flash_t *fl, int argc, char **argv, int app_at)
{
    size_t len = 1;
    for (int i = 0; i < argc; ++i) {
        len += strlen(argv[i]) + 1;
    }
    char *env = calloc(1, len);
    for (int i = 0; env && i < argc; ++i) {
        strcat(env, argv[i]);
        strcat(env, i + 1 < argc ? "\x1f" : "");
    }
    setenv("TANDEM_BOOT_ARGV", env ? env : "", 1);
    free(env);
    static char *app_argv[256], key_arg[64];
    int na = 0;
    for (int i = app_at; i < argc && na < 253; ++i) {
        app_argv[na++] = argv[i];
    }
    if (key_for_app(fl, key_arg, sizeof key_arg)) {
        app_argv[na++] = "--key";
        app_argv[na++] = key_arg;
    }
    app_argv[na] = NULL;
    return app_argv;
}

/* the key's memory file closed here once the application has had it (a board reads its slot each start) */
static void drop_key(char **app_argv)
{
    for (int i = 0; app_argv[i] && app_argv[i + 1]; ++i) {
        int fd;
        if (!strcmp(app_argv[i], "--key") && sscanf(app_argv[i + 1], "/proc/self/fd/%d", &fd) == 1 && fd > 2) {
            close(fd);
        }
    }
}

/* the flash lost its power: a cut (the process ends, as the board's power does) or the watchdog's reset
 * (the bootloader starts again: said, and on) */
static void power_gone(sim_flash_t *sim)
{
    if (!sim->wdg_fired) {
        fprintf(stderr, "tandem_boot: power cut in operation %u, at %.3f ms on the flash's clock\n", sim->ops,
                (double)sim->now_ns / 1e6);
        _exit(9);
    }
    fprintf(stderr, "tandem_boot: the watchdog reset the board at %.3f ms on the flash's clock\n",
            (double)sim->now_ns / 1e6);
    sim_flash_power_up(sim);
}

int main(int argc, char **argv)
{
    const char *path = NULL, *url = NULL;
    int stay = 0, app_at = 0;
    long die_after = -1, lose = -1, cut_op = 0, lsi_hz = G474_LSI_HZ_MAX;
    int wall = 0;
    double up_within = 5.0;
    bool power_on = true;          /* the process's start is the board's power-up */
    static volatile uint32_t tries; /* the starts' count (boot.h), kept over the board's resets */
    sim_flash_times_t times = sim_flash_typical();
    for (int i = 1; i < argc; ++i) {
        if (!strcmp(argv[i], "--flash") && i + 1 < argc) {
            path = argv[++i];
        } else if (!strcmp(argv[i], "--bus") && i + 1 < argc) {
            url = argv[++i];
        } else if (!strcmp(argv[i], "--stay")) {
            stay = 1;
        } else if (!strcmp(argv[i], "--die-after-frames") && i + 1 < argc) {
            if (!count_arg(argv[i], argv[i + 1], 0, &die_after)) {
                return 2;
            }
            ++i;
        } else if (!strcmp(argv[i], "--lose-frame") && i + 1 < argc) {
            if (!count_arg(argv[i], argv[i + 1], 1, &lose)) {
                return 2;
            }
            ++i;
        } else if (!strcmp(argv[i], "--loss") && i + 1 < argc) {
            if (!count_arg(argv[i], argv[i + 1], 0, &g_loss_pm)) {
                return 2;
            }
            if (g_loss_pm > 1000) {
                fprintf(stderr, "tandem_boot: --loss is frames lost in 1000, from 0 to 1000, got %ld\n", g_loss_pm);
                return 2;
            }
            ++i;
        } else if (!strcmp(argv[i], "--flash-times") && i + 1 < argc) {
            ++i;
            if (strcmp(argv[i], "typ") && strcmp(argv[i], "max")) {
                fprintf(stderr, "tandem_boot: --flash-times is typ or max, got '%s'\n", argv[i]);
                return 2;
            }
            times = strcmp(argv[i], "typ") ? sim_flash_slowest() : sim_flash_typical();
        } else if (!strcmp(argv[i], "--up-within") && i + 1 < argc) {
            char *end;
            up_within = strtod(argv[++i], &end);
            if (!*argv[i] || *end || !(up_within > 0 && up_within <= 3600)) {
                fprintf(stderr, "tandem_boot: --up-within is seconds, more than 0 and up to 3600, got '%s'\n", argv[i]);
                return 2;
            }
        } else if (!strcmp(argv[i], "--wall-clock")) {
            wall = 1;
        } else if (!strcmp(argv[i], "--cut-in-op") && i + 1 < argc) {
            if (!count_arg(argv[i], argv[i + 1], 1, &cut_op)) {
                return 2;
            }
            ++i;
        } else if (!strcmp(argv[i], "--lsi-hz") && i + 1 < argc) {
            if (!count_arg(argv[i], argv[i + 1], 1, &lsi_hz)) {
                return 2;
            }
            if (lsi_hz < (long)G474_LSI_HZ_MIN || lsi_hz > (long)G474_LSI_HZ_MAX) {
                fprintf(stderr, "tandem_boot: --lsi-hz is the LSI's %u to %u Hz (the datasheet's range), got %ld\n",
                        G474_LSI_HZ_MIN, G474_LSI_HZ_MAX, lsi_hz);
                return 2;
            }
            ++i;
        } else if (!strcmp(argv[i], "--app")) {
            if (i + 1 >= argc) {
                fprintf(stderr, "tandem_boot: --app needs the program to run (and its arguments)\n");
                return 2;
            }
            app_at = i + 1;
            break;
        } else if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) {
            usage(stdout);
            return 0;
        } else {
            fprintf(stderr, "tandem_boot: unknown argument '%s'\n", argv[i]);
            usage(stderr);
            return 2;
        }
    }
    if (!path || !url) {
        fprintf(stderr, "tandem_boot: %s is missing\n", !path ? "--flash FILE" : "--bus URL");
        usage(stderr);
        return 2;
    }
    char err[256];
    /* the bus first: a bus that cannot be opened leaves no flash file behind */
    if (!(g_bus = tandem_bus_open(url, err, sizeof err))) {
        fprintf(stderr, "tandem_boot: %s\n", err);
        return 1;
    }
    static const boot_flash_t geometry = {BOOT_G474_BASE, BOOT_G474_SIZE, BOOT_G474_SECTOR, BOOT_G474_APP_START,
                                          BOOT_G474_BASE + BOOT_G474_SIZE, NULL, NULL, NULL, NULL,
                                          BOOT_G474_RAM_BASE, BOOT_G474_RAM_SIZE, BOOT_G474_KEY_ADDR, f_random,
                                          TANDEM_BOARD_G474, NULL};
    boot_flash_t fl = geometry;
    static flash_file_t ff;
    if (flash_file_open(&ff, path, &fl, times, err, sizeof err) != 0) {
        fprintf(stderr, "tandem_boot: %s\n", err);
        return 2;
    }
    sim_flash_bind(&ff.sim, &fl);
    g_sim = &ff.sim;
    ff.sim.on_time = wall ? sleep_for : NULL;
    ff.sim.cut_in_op = (uint32_t)cut_op;
    /* the bootloader's watchdog at its nominal reload (boot_g474.c), on this LSI */
    const uint32_t reload = G474_BOOT_WATCHDOG_MS * G474_LSI_HZ_NOMINAL / G474_IWDG_PRESCALER / 1000u;
    for (;;) {
        boot_desc_t d;
        sim_flash_watchdog(&ff.sim, reload, G474_IWDG_PRESCALER, (uint32_t)lsi_hz); /* first, as on the board */
        const boot_app_state_t s = boot_app_check(&fl, &d);
        if (ff.sim.off) {
            power_gone(&ff.sim);
            continue;
        }
        bool gave_up = false;
        if (!stay && s == BOOT_APP_VALID && app_at && !boot_try_start(&tries, power_on)) {
            gave_up = true; /* three starts that never came up: the bootloader stays (boot.h) */
        } else if (!stay && s == BOOT_APP_VALID && app_at) {
            fprintf(stderr, "tandem_boot: %s (%u bytes, CRC 0x%08x): booting %s\n", boot_app_state_text(s), d.size,
                    d.crc, argv[app_at]);
            char **app_argv = app_command(&fl, argc, argv, app_at);
            tandem_bus_close(g_bus); /* the application's now */
            g_bus = NULL;
            int status;
            char why[512];
            const bool up = boot_start_app(app_argv, up_within, &status, why, sizeof why);
            drop_key(app_argv);
            if (up) {
                flash_file_close(&ff);
                return status; /* it ran and ended: so does the board */
            }
            fprintf(stderr, "tandem_boot: %s (start %u of %u): the watchdog resets the board\n", why,
                    (unsigned)(tries & 0xFFu), BOOT_TRIES_MAX);
            power_on = false;
            if (!(g_bus = tandem_bus_open(url, err, sizeof err))) {
                fprintf(stderr, "tandem_boot: %s\n", err);
                return 1;
            }
            continue;
        }
        power_on = false;
        tries = 0; /* the bootloader in charge: the next reset tries the image afresh (boot.h) */
        if (gave_up) {
            fprintf(stderr, "tandem_boot: the image did not come up in %u starts: staying in the bootloader\n",
                    BOOT_TRIES_MAX);
        } else {
            fprintf(stderr, "tandem_boot: %s: staying in the bootloader%s\n", stay ? "asked to" : boot_app_state_text(s),
                    !stay && s == BOOT_APP_VALID ? " (no --app to run)" : "");
        }
        static boot_t b;
        boot_init(&b, &fl, on_send, NULL, stay);
        stay = 0;
        long frames = 0;
        while (!b.reset_requested) {
            hal_can_frame_t f;
            const int r = tandem_bus_recv(g_bus, &f, 1000);
            if (r < 0 || g_bus_dead) {
                fprintf(stderr, "tandem_boot: the bus is gone\n");
                return 1;
            }
            if (r == 1 && f.id == TANDEM_PROTO_UDS_REQUEST_FRAME_ID) {
                if (++frames != lose && !lost_on_the_bus()) { /* a lost one never arrives */
                    boot_on_frame(&b, &f);
                }
                sim_flash_kick(&ff.sim); /* the main loop's kick, after each frame (boot_g474.c) */
                if (ff.write_failed) {
                    fprintf(stderr, "tandem_boot: cannot write the flash file '%s' (a full disk?): it no longer "
                                    "holds what the board does; stopped\n", path);
                    return 2;
                }
                if (ff.sim.off) {
                    break; /* a power cut (gone) or the watchdog's reset (it starts again) */
                }
                if (frames == die_after) {
                    _exit(9); /* the power goes: whatever is in the file stays */
                }
            }
        }
        if (ff.sim.off) {
            power_gone(&ff.sim);
            continue;
        }
        fprintf(stderr, "tandem_boot: reset after %u requests\n", (unsigned)b.requests);
    }
}
