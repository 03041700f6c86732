/* boot_start.c - the application started with the watchdog standing by (boot_start.h). */
#define _GNU_SOURCE
#include "boot_start.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec / 1e9;
}

/* the application's group, while it runs: a signal that ends the bootloader ends it too (its group is its
 * own, so a terminal's Ctrl-C reaches only the bootloader) */
static volatile pid_t g_group;

static void end_with_group(int sig)
{
    if (g_group > 0) {
        kill(-g_group, SIGKILL);
    }
    signal(sig, SIG_DFL);
    raise(sig);
}

static int exit_status(int st) { return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st); }

bool boot_start_app(char *const argv[], double up_within_s, int *status, char *why, size_t n)
{
    int up[2];
    if (pipe2(up, O_CLOEXEC) != 0) {
        snprintf(why, n, "cannot make the application's pipe: %s", strerror(errno));
        return false;
    }
    const pid_t parent = getpid();
    const pid_t child = fork();
    if (child < 0) {
        snprintf(why, n, "cannot start %s: %s", argv[0], strerror(errno));
        close(up[0]);
        close(up[1]);
        return false;
    }
    if (child == 0) {
        setpgid(0, 0); /* a group of its own: the watchdog's reset takes whatever it started too */
        prctl(PR_SET_PDEATHSIG, SIGKILL); /* the board goes with its bootloader: no orphan on the bus */
        if (getppid() != parent) {
            _exit(127); /* the bootloader went before that was set */
        }
        close(up[0]);
        const int fd = fcntl(up[1], F_DUPFD, 3); /* without close-on-exec, above the standard three */
        char text[16];
        snprintf(text, sizeof text, "%d", fd);
        setenv("TANDEM_BOOT_UP_FD", text, 1);
        execvp(argv[0], argv);
        fprintf(stderr, "tandem_boot: cannot run %s: %s\n", argv[0], strerror(errno));
        _exit(127);
    }
    close(up[1]);
    g_group = child;
    signal(SIGTERM, end_with_group);
    signal(SIGINT, end_with_group);
    signal(SIGHUP, end_with_group);
    const double until = now_s() + up_within_s;
    int st;
    for (;;) {
        const double left = until - now_s();
        struct pollfd p = {up[0], POLLIN, 0};
        const int r = left > 0 ? poll(&p, 1, (int)(left * 1000) + 1) : 0;
        if (r < 0 && errno == EINTR) {
            continue;
        }
        if (r == 0) {
            kill(-child, SIGKILL); /* the watchdog's reset: the application and what it started */
            waitpid(child, &st, 0);
            g_group = 0;
            close(up[0]);
            snprintf(why, n, "%s did not come up within %g s", argv[0], up_within_s);
            return false;
        }
        char c;
        const ssize_t got = read(up[0], &c, 1);
        if (got == 1) {
            break; /* up */
        }
        /* closed without a word: it ended, or it exec'd something that does not say (the bootloader, on a
         * programming session): which, its state shows within a moment */
        for (int i = 0; i < 250 && waitpid(child, &st, WNOHANG) == 0; ++i) {
            usleep(2000);
        }
        if (waitpid(child, &st, WNOHANG) == child || kill(child, 0) != 0) {
            g_group = 0;
            close(up[0]);
            snprintf(why, n, "%s ended (status %d) before it came up", argv[0], exit_status(st));
            return false;
        }
        break; /* handed over: it lives on as what it exec'd */
    }
    close(up[0]);
    while (waitpid(child, &st, 0) < 0 && errno == EINTR) {
    }
    g_group = 0;
    *status = exit_status(st);
    return true;
}
