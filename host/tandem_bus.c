#define _GNU_SOURCE
#include "tandem_bus.h"

#include <errno.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/ioctl.h>

#include "socketcand_text.h"

enum kind { K_SOCKETCAN, K_HUB, K_INPROC };

#define INPROC_QUEUE 1024

struct tandem_bus {
    enum kind kind;
    int fd;
    /* hub: receive buffer of ASCII */
    char buf[8192];
    size_t len;
    unsigned long bad_lines;
    /* inproc */
    char name[64];
    hal_can_frame_t q[INPROC_QUEUE];
    unsigned head, tail;
    struct tandem_bus *next;
};

static pthread_mutex_t g_inproc_lock = PTHREAD_MUTEX_INITIALIZER;
static struct tandem_bus *g_inproc;

static void set_err(char *err, size_t n, const char *fmt, const char *a)
{
    if (err && n) {
        snprintf(err, n, fmt, a);
    }
}

static int write_all(int fd, const char *s, size_t n)
{
    while (n) {
        ssize_t w = send(fd, s, n, MSG_NOSIGNAL);
        if (w < 0) {
            if (errno == EINTR) {
                continue;
            }
            return -1;
        }
        s += w;
        n -= (size_t)w;
    }
    return 0;
}

/* read until buf holds a complete "< ... >" element; returns its length incl. '>' or -1 */
/* poll one descriptor for input, waiting timeout_us (< 0: forever) to the microsecond: a wait counted in
 * whole milliseconds returns at once for the last part of one, and a caller that waits to a deadline would
 * spin there (at a real-time priority it starves the threads that would bring what it waits for) */
static int poll_in(int fd, long timeout_us)
{
    struct pollfd p = {.fd = fd, .events = POLLIN};
    struct timespec ts = {timeout_us / 1000000L, (timeout_us % 1000000L) * 1000L};
    return ppoll(&p, 1, timeout_us < 0 ? NULL : &ts, NULL);
}

static int read_element(tandem_bus_t *b, long timeout_us)
{
    for (;;) {
        char *gt = memchr(b->buf, '>', b->len);
        if (gt) {
            return (int)(gt - b->buf) + 1;
        }
        if (b->len >= sizeof b->buf - 1) {
            b->len = 0; /* garbage without a closing bracket: drop it */
            b->bad_lines++;
        }
        int r = poll_in(b->fd, timeout_us);
        if (r == 0) {
            return 0;
        }
        if (r < 0) {
            /* a signal: return as a timeout, so that the caller sees its flags */
            return errno == EINTR ? 0 : -1;
        }
        ssize_t n = recv(b->fd, b->buf + b->len, sizeof b->buf - 1 - b->len, 0);
        if (n <= 0) {
            return -1;
        }
        b->len += (size_t)n;
    }
}

static void consume(tandem_bus_t *b, int n)
{
    memmove(b->buf, b->buf + n, b->len - (size_t)n);
    b->len -= (size_t)n;
}

/* the next element is `want`; else -1, with what came instead in `got` (empty where nothing came) */
static int expect(tandem_bus_t *b, const char *want, char *got, size_t gotlen)
{
    got[0] = 0;
    int n = read_element(b, 5000000L);
    if (n <= 0) {
        return -1;
    }
    char el[256];
    int m = n < (int)sizeof el - 1 ? n : (int)sizeof el - 1;
    memcpy(el, b->buf, (size_t)m);
    el[m] = 0;
    consume(b, n);
    const char *s = socketcand_skip_blank(el);
    if (strcmp(s, want) == 0) {
        return 0;
    }
    snprintf(got, gotlen, "%s", s);
    return -1;
}

static tandem_bus_t *open_hub(const char *hostport, char *err, size_t errlen)
{
    /* hub:TOKEN@HOST:PORT opens a hub started with --token TOKEN by that name; else can0 */
    char host[128], open_el[96] = "< open can0 >";
    const char *at = strchr(hostport, '@');
    if (at) {
        const size_t tl = (size_t)(at - hostport);
        if (tl < 1 || tl > 63 || memchr(hostport, ' ', tl) || memchr(hostport, '<', tl) || memchr(hostport, '>', tl)) {
            set_err(err, errlen, "bad hub token in '%s' (want hub:TOKEN@HOST:PORT, 1-63 characters)", hostport);
            return NULL;
        }
        snprintf(open_el, sizeof open_el, "< open %.*s >", (int)tl, hostport);
        hostport = at + 1;
    }
    const char *colon = strrchr(hostport, ':');
    if (!colon || colon == hostport || (size_t)(colon - hostport) >= sizeof host) {
        set_err(err, errlen, "bad hub address '%s' (want hub:HOST:PORT)", hostport);
        return NULL;
    }
    memcpy(host, hostport, (size_t)(colon - hostport));
    host[colon - hostport] = 0;
    struct addrinfo hints = {.ai_family = AF_INET, .ai_socktype = SOCK_STREAM}, *ai = NULL;
    if (getaddrinfo(host, colon + 1, &hints, &ai) != 0 || !ai) {
        set_err(err, errlen, "cannot resolve hub address '%s'", hostport);
        return NULL;
    }
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    if (fd < 0 || connect(fd, ai->ai_addr, ai->ai_addrlen) != 0) {
        freeaddrinfo(ai);
        if (fd >= 0) {
            close(fd);
        }
        set_err(err, errlen, "cannot connect to the hub at '%s' (is it running?)", hostport);
        return NULL;
    }
    freeaddrinfo(ai);
    int one = 1;
    setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    tandem_bus_t *b = calloc(1, sizeof *b);
    b->kind = K_HUB;
    b->fd = fd;
    char got[200];
    if (expect(b, "< hi >", got, sizeof got) || write_all(fd, open_el, strlen(open_el)) ||
        expect(b, "< ok >", got, sizeof got) || write_all(fd, "< rawmode >", 11) || expect(b, "< ok >", got, sizeof got)) {
        if (strncmp(got, "< error ", 8) == 0) { /* the hub's own reason: full, a wrong token, ... */
            char why[300];
            snprintf(why, sizeof why, "the hub at '%s' refused: %.*s", hostport, (int)strcspn(got + 8, ">"), got + 8);
            set_err(err, errlen, "%s", why);
        } else {
            set_err(err, errlen, "the hub at '%s' did not answer the socketcand handshake", hostport);
        }
        close(fd);
        free(b);
        return NULL;
    }
    return b;
}

static tandem_bus_t *open_socketcan(const char *ifname, char *err, size_t errlen)
{
    int fd = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (fd < 0) {
        set_err(err, errlen, "this kernel has no SocketCAN (socket(PF_CAN) failed: %s); use --bus hub or ./tandem vcan-vm",
                strerror(errno));
        return NULL;
    }
    struct ifreq ifr;
    memset(&ifr, 0, sizeof ifr);
    snprintf(ifr.ifr_name, sizeof ifr.ifr_name, "%s", ifname);
    if (ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
        close(fd);
        set_err(err, errlen, "no CAN interface '%s' (create it: ./tandem vcan up)", ifname);
        return NULL;
    }
    struct sockaddr_can addr = {.can_family = AF_CAN, .can_ifindex = ifr.ifr_ifindex};
    if (bind(fd, (struct sockaddr *)&addr, sizeof addr) < 0) {
        close(fd);
        set_err(err, errlen, "cannot bind to CAN interface '%s'", ifname);
        return NULL;
    }
    /* room for what comes while the process is not scheduled (a loaded host): 4 MiB holds about a second
     * of the 1 kHz traffic at the kernel's ~0.7 KiB per frame; the default (~200 KiB) drops frames after
     * a stall of a quarter of that. Forced where permitted (root), else as far as rmem_max allows */
    const int rcvbuf = 4 << 20;
    if (setsockopt(fd, SOL_SOCKET, SO_RCVBUFFORCE, &rcvbuf, sizeof rcvbuf) != 0) {
        (void)setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
    }
    tandem_bus_t *b = calloc(1, sizeof *b);
    b->kind = K_SOCKETCAN;
    b->fd = fd;
    return b;
}

static tandem_bus_t *open_inproc(const char *name)
{
    tandem_bus_t *b = calloc(1, sizeof *b);
    b->kind = K_INPROC;
    b->fd = -1;
    snprintf(b->name, sizeof b->name, "%s", name);
    pthread_mutex_lock(&g_inproc_lock);
    b->next = g_inproc;
    g_inproc = b;
    pthread_mutex_unlock(&g_inproc_lock);
    return b;
}

tandem_bus_t *tandem_bus_open(const char *url, char *err, size_t errlen)
{
    if (strncmp(url, "socketcan:", 10) == 0) {
        return open_socketcan(url + 10, err, errlen);
    }
    if (strncmp(url, "hub:", 4) == 0) {
        return open_hub(url + 4, err, errlen);
    }
    if (strncmp(url, "inproc:", 7) == 0) {
        return open_inproc(url + 7);
    }
    set_err(err, errlen, "unknown bus '%s' (want socketcan:IF, hub:HOST:PORT or inproc:NAME)", url);
    return NULL;
}

int tandem_bus_send(tandem_bus_t *b, const hal_can_frame_t *f)
{
    switch (b->kind) {
    case K_SOCKETCAN: {
        struct can_frame cf;
        memset(&cf, 0, sizeof cf);
        cf.can_id = f->id & CAN_SFF_MASK;
        cf.can_dlc = f->dlc;
        memcpy(cf.data, f->data, f->dlc);
        return write(b->fd, &cf, sizeof cf) == (ssize_t)sizeof cf ? 0 : -1;
    }
    case K_HUB: {
        char line[64];
        int n = socketcand_format_send(line, sizeof line, f);
        return write_all(b->fd, line, (size_t)n);
    }
    case K_INPROC:
        pthread_mutex_lock(&g_inproc_lock);
        for (tandem_bus_t *o = g_inproc; o; o = o->next) {
            if (o != b && strcmp(o->name, b->name) == 0 && o->tail - o->head < INPROC_QUEUE) {
                o->q[o->tail % INPROC_QUEUE] = *f;
                o->tail++;
            }
        }
        pthread_mutex_unlock(&g_inproc_lock);
        return 0;
    }
    return -1;
}

int tandem_bus_send_many(tandem_bus_t *b, const hal_can_frame_t *f, int n)
{
    if (b->kind != K_HUB) {
        for (int i = 0; i < n; ++i) {
            if (tandem_bus_send(b, &f[i]) != 0) {
                return -1;
            }
        }
        return 0;
    }
    char out[4096];
    size_t len = 0;
    for (int i = 0; i < n; ++i) {
        if (len + 64 > sizeof out) {
            if (write_all(b->fd, out, len) != 0) {
                return -1;
            }
            len = 0;
        }
        len += (size_t)socketcand_format_send(out + len, sizeof out - len, &f[i]);
    }
    return len ? write_all(b->fd, out, len) : 0;
}

int tandem_bus_recv(tandem_bus_t *b, hal_can_frame_t *f, int timeout_ms)
{
    return tandem_bus_recv_us(b, f, timeout_ms < 0 ? -1L : timeout_ms * 1000L);
}

int tandem_bus_recv_us(tandem_bus_t *b, hal_can_frame_t *f, long timeout_us)
{
    switch (b->kind) {
    case K_SOCKETCAN: {
        int r = poll_in(b->fd, timeout_us);
        if (r <= 0) {
            return r < 0 && errno != EINTR ? -1 : 0;
        }
        struct can_frame cf;
        if (read(b->fd, &cf, sizeof cf) != (ssize_t)sizeof cf) {
            return -1;
        }
        memset(f, 0, sizeof *f);
        f->id = cf.can_id & CAN_SFF_MASK;
        f->dlc = cf.can_dlc > 8 ? 8 : cf.can_dlc;
        memcpy(f->data, cf.data, f->dlc);
        return 1;
    }
    case K_HUB:
        for (;;) {
            int n = read_element(b, timeout_us);
            if (n <= 0) {
                return n;
            }
            int ok = socketcand_parse_frame(b->buf, (size_t)n, f);
            consume(b, n);
            if (ok) {
                return 1;
            }
            b->bad_lines++;
        }
    case K_INPROC: {
        pthread_mutex_lock(&g_inproc_lock);
        int got = 0;
        if (b->head != b->tail) {
            *f = b->q[b->head % INPROC_QUEUE];
            b->head++;
            got = 1;
        }
        pthread_mutex_unlock(&g_inproc_lock);
        return got;
    }
    }
    return -1;
}

void tandem_bus_close(tandem_bus_t *b)
{
    if (!b) {
        return;
    }
    if (b->kind == K_INPROC) {
        pthread_mutex_lock(&g_inproc_lock);
        for (tandem_bus_t **pp = &g_inproc; *pp; pp = &(*pp)->next) {
            if (*pp == b) {
                *pp = b->next;
                break;
            }
        }
        pthread_mutex_unlock(&g_inproc_lock);
    } else if (b->fd >= 0) {
        close(b->fd);
    }
    free(b);
}

unsigned long tandem_bus_bad_lines(const tandem_bus_t *b) { return b->bad_lines; }
