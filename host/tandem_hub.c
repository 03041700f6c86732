#define _GNU_SOURCE
#include "tandem_hub.h"

#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "socketcand_text.h"

#define MAX_CLIENTS 128
#define OUT_QUEUE (256 * 1024) /* bytes queued for one client before its elements are dropped */
#define HANDSHAKE_MS 3000      /* a client not in rawmode by then is told so and closed: idle sockets hold no slot */
#define STALL_MS 3000          /* a client with a full queue that reads nothing for this long is closed */
#define WRONG_TOKEN_MS 1000    /* a wrong token: the connection is closed this long after, nothing else heard */

typedef struct {
    int fd;
    int state; /* 0 greeted, 1 opened, 2 rawmode */
    char buf[4096];
    size_t len;
    char *out;               /* whole elements waiting to be sent: out[head .. head + out_len) */
    size_t head, out_len;
    long hold_until_ms;      /* frames for a client just in rawmode wait until then (see serve) */
    long since_ms;           /* when it connected (the handshake's deadline runs from here) */
    long full_since_ms;      /* since when its queue has dropped elements and it has read nothing (0: it reads) */
    int wrong_token;         /* it opened the bus by a wrong name: closed soon, heard no more */
} client_t;

static long now_ms(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (long)t.tv_sec * 1000 + t.tv_nsec / 1000000;
}

/* a client waits for the hub's frames this long after its rawmode "< ok >":
 * python-can's socketcand client reads that reply on its own, and fails on
 * "< ok >< frame ... >" arriving in one piece */
#define RAWMODE_HOLD_MS 30

struct tandem_hub {
    int lfd, port;
    int wake[2];
    pthread_t th;
    int threaded; /* its thread serves it (else tandem_hub_pump, in the caller's) */
    client_t c[MAX_CLIENTS];
    int n;
    _Atomic unsigned long dropped, malformed, timed_out, stalled; /* read by other threads while it serves */
    char token[64]; /* non-empty: a client must open the bus by this name (python-can: channel=token) */
};

/* queue a whole element for client c, or drop it (counted) when the client
 * does not keep up: nobody's slowness stalls the hub, and nobody receives a
 * piece of an element */
static void queue(tandem_hub_t *h, client_t *c, const char *s, size_t n)
{
    if (c->head + c->out_len + n > OUT_QUEUE) {
        memmove(c->out, c->out + c->head, c->out_len);
        c->head = 0;
    }
    if (c->out_len + n > OUT_QUEUE) {
        h->dropped++;
        if (!c->full_since_ms) {
            c->full_since_ms = now_ms();
        }
        return;
    }
    memcpy(c->out + c->head + c->out_len, s, n);
    c->out_len += n;
}

static void say(tandem_hub_t *h, client_t *c, const char *s) { queue(h, c, s, strlen(s)); }

/* send what the socket takes now, without blocking */
static void flush(client_t *c)
{
    while (c->out_len) {
        ssize_t w = send(c->fd, c->out + c->head, c->out_len, MSG_NOSIGNAL | MSG_DONTWAIT);
        if (w <= 0) {
            return; /* full (later, on POLLOUT) or gone (the read side notices) */
        }
        c->head += (size_t)w;
        c->out_len -= (size_t)w;
        c->full_since_ms = 0; /* it reads: a slow reader loses frames, it is not closed */
    }
    c->head = 0;
}

static void drop_client(tandem_hub_t *h, int i)
{
    close(h->c[i].fd);
    free(h->c[i].out);
    h->c[i] = h->c[h->n - 1];
    h->n--;
}

static void broadcast(tandem_hub_t *h, int from, const hal_can_frame_t *f)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    char line[96];
    int k = socketcand_format_frame(line, sizeof line, f, (long)ts.tv_sec, ts.tv_nsec / 1000);
    for (int i = 0; i < h->n; ++i) {
        if (i != from && h->c[i].state == 2) {
            queue(h, &h->c[i], line, (size_t)k);
        }
    }
}

/* handle every complete element in client i's buffer */
static void serve(tandem_hub_t *h, int i)
{
    client_t *c = &h->c[i];
    if (c->wrong_token) {
        c->len = 0;
        return;
    }
    for (;;) {
        char *gt = memchr(c->buf, '>', c->len);
        if (!gt) {
            if (c->len >= sizeof c->buf - 1) {
                h->malformed++;
                c->len = 0;
            }
            return;
        }
        size_t n = (size_t)(gt - c->buf) + 1;
        char el[256];
        size_t m = n < sizeof el - 1 ? n : sizeof el - 1;
        memcpy(el, c->buf, m);
        el[m] = 0;
        memmove(c->buf, c->buf + n, c->len - n);
        c->len -= n;
        const char *s = socketcand_skip_blank(el);
        hal_can_frame_t f;
        if (c->state == 2 && socketcand_parse_send(s, strlen(s), &f)) {
            broadcast(h, i, &f);
        } else if (strncmp(s, "< open ", 7) == 0) {
            const char *name = s + 7;
            const size_t nl = strcspn(name, " >");
            if (c->state == 2) {
                say(h, c, "< error the bus is open already >"); /* it stays in rawmode */
            } else if (h->token[0] && (nl != strlen(h->token) || strncmp(name, h->token, nl) != 0)) {
                /* no second guess on this connection: closed a second from now (guessing costs connections) */
                say(h, c, "< error this bus opens by its token only: closing >");
                c->wrong_token = 1;
                c->since_ms = now_ms() - HANDSHAKE_MS + WRONG_TOKEN_MS;
                c->len = 0;
                return;
            } else {
                c->state = 1;
                say(h, c, "< ok >");
            }
        } else if (strcmp(s, "< rawmode >") == 0 && c->state >= 1) {
            c->state = 2;
            say(h, c, "< ok >");
            flush(c); /* the reply alone; the frames from now on are held a moment */
            c->hold_until_ms = now_ms() + RAWMODE_HOLD_MS;
        } else if (strcmp(s, "< echo >") == 0) {
            say(h, c, "< echo >");
        } else {
            h->malformed++;
            say(h, c, "< error malformed >");
        }
    }
}

/* One turn of the hub: wait up to max_ms (-1: until something happens) for
 * clients, serve what came. 1: the wake pipe asked it to stop. */
static int turn(tandem_hub_t *h, int max_ms)
{
    struct pollfd p[MAX_CLIENTS + 2];
    {
        p[0] = (struct pollfd){.fd = h->lfd, .events = POLLIN};
        p[1] = (struct pollfd){.fd = h->wake[0], .events = POLLIN};
        for (int i = 0; i < h->n; ++i) {
            p[i + 2] = (struct pollfd){.fd = h->c[i].fd, .events = (short)(POLLIN | (h->c[i].out_len ? POLLOUT : 0))};
        }
        int nc = h->n, timeout = -1;
        const long now = now_ms();
        for (int i = 0; i < h->n; ++i) {
            if (h->c[i].state < 2) {
                const long left = h->c[i].since_ms + HANDSHAKE_MS - now;
                timeout = timeout < 0 || left < timeout ? (int)(left > 0 ? left : 0) : timeout;
            }
            if (h->c[i].hold_until_ms > now) {
                const int left = (int)(h->c[i].hold_until_ms - now);
                timeout = timeout < 0 || left < timeout ? left : timeout;
                p[i + 2].events = POLLIN; /* nothing to send before then */
            }
        }
        if (max_ms >= 0 && (timeout < 0 || timeout > max_ms)) {
            timeout = max_ms;
        }
        if (poll(p, (nfds_t)(nc + 2), timeout) < 0) {
            return errno == EINTR ? 0 : 1;
        }
        if (p[1].revents) {
            return 1;
        }
        /* serve clients in index order: deterministic for a given arrival order */
        for (int i = nc - 1; i >= 0; --i) {
            if (!(p[i + 2].revents & (POLLIN | POLLHUP | POLLERR))) {
                continue;
            }
            client_t *c = &h->c[i];
            ssize_t r = recv(c->fd, c->buf + c->len, sizeof c->buf - 1 - c->len, 0);
            if (r <= 0) {
                drop_client(h, i);
                continue;
            }
            c->len += (size_t)r;
            serve(h, i);
        }
        const long after = now_ms();
        for (int i = h->n - 1; i >= 0; --i) {
            if (h->c[i].state < 2 && after >= h->c[i].since_ms + HANDSHAKE_MS) {
                if (!h->c[i].wrong_token) {
                    say(h, &h->c[i], "< error no rawmode within 3 s: closed >");
                    flush(&h->c[i]);
                }
                h->timed_out++;
                drop_client(h, i);
            } else if (h->c[i].full_since_ms && after - h->c[i].full_since_ms >= STALL_MS) {
                h->stalled++; /* it has not read for STALL_MS: its slot goes to those who do */
                drop_client(h, i);
            }
        }
        for (int i = 0; i < h->n; ++i) {
            if (h->c[i].hold_until_ms <= after) {
                flush(&h->c[i]);
            }
        }
        /* every connection waiting (up to 16 a turn): a burst of connects is not left to SYN retransmits */
        for (int k = 0; k < 16 && (p[0].revents & POLLIN); ++k) {
            int fd = accept4(h->lfd, NULL, NULL, SOCK_CLOEXEC);
            if (fd < 0) {
                break; /* none left (the listening socket does not block) */
            }
            if (h->n == MAX_CLIENTS) {
                /* full: the client that has not read for longest makes room, if one is behind at all */
                int worst = -1;
                for (int i = 0; i < h->n; ++i) {
                    if (h->c[i].full_since_ms && (worst < 0 || h->c[i].full_since_ms < h->c[worst].full_since_ms)) {
                        worst = i;
                    }
                }
                if (worst >= 0) {
                    h->stalled++;
                    drop_client(h, worst);
                }
            }
            {
                char *out = h->n < MAX_CLIENTS ? malloc(OUT_QUEUE) : NULL;
                if (!out) {
                    static const char full[] = "< error the hub serves 128 clients at most, and all of them read >";
                    (void)!send(fd, full, sizeof full - 1, MSG_NOSIGNAL | MSG_DONTWAIT);
                    close(fd);
                } else {
                    int one = 1;
                    setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
                    int sz = 512 * 1024; /* the kernel doubles it: with the queue some 3 s of a busy bus */
                    setsockopt(fd, SOL_SOCKET, SO_SNDBUF, &sz, sizeof sz);
                    h->c[h->n] = (client_t){.fd = fd, .out = out, .since_ms = now_ms()};
                    say(h, &h->c[h->n], "< hi >");
                    flush(&h->c[h->n]);
                    h->n++;
                }
            }
        }
    }
    return 0;
}

static void *run(void *arg)
{
    tandem_hub_t *h = arg;
    while (!turn(h, -1)) {
    }
    return NULL;
}

void tandem_hub_take(tandem_hub_t *h)
{
    if (h->threaded) {
        (void)!write(h->wake[1], "x", 1);
        pthread_join(h->th, NULL);
        h->threaded = 0;
        char x;
        (void)!read(h->wake[0], &x, 1); /* the pipe empty again: a turn is not taken for a stop */
    }
}

void tandem_hub_pump(tandem_hub_t *h, int max_ms)
{
    if (!h->threaded) {
        (void)turn(h, max_ms < 0 ? 0 : max_ms);
    }
}

tandem_hub_t *tandem_hub_start(const char *host, int port, char *err, unsigned long errlen)
{
    return tandem_hub_start_token(host, port, NULL, err, errlen);
}

tandem_hub_t *tandem_hub_start_token(const char *host, int port, const char *token, char *err, unsigned long errlen)
{
    tandem_hub_t *h = calloc(1, sizeof *h);
    if (token) {
        snprintf(h->token, sizeof h->token, "%s", token);
    }
    /* not inherited by the firmware a HIL run forks; never blocking the hub's thread on accept */
    h->lfd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    int one = 1;
    setsockopt(h->lfd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_port = htons((uint16_t)port)};
    if (inet_pton(AF_INET, host, &a.sin_addr) != 1 || bind(h->lfd, (struct sockaddr *)&a, sizeof a) != 0 ||
        listen(h->lfd, 128) != 0) {
        if (err) {
            snprintf(err, errlen, "hub cannot listen on %s:%d: %s", host, port, strerror(errno));
        }
        close(h->lfd);
        free(h);
        return NULL;
    }
    socklen_t al = sizeof a;
    getsockname(h->lfd, (struct sockaddr *)&a, &al);
    h->port = ntohs(a.sin_port);
    if (pipe2(h->wake, O_CLOEXEC) != 0 || pthread_create(&h->th, NULL, run, h) != 0) {
        close(h->lfd);
        free(h);
        return NULL;
    }
    h->threaded = 1;
    return h;
}

int tandem_hub_port(const tandem_hub_t *h) { return h->port; }
unsigned long tandem_hub_dropped(const tandem_hub_t *h) { return h->dropped; }
unsigned long tandem_hub_malformed(const tandem_hub_t *h) { return h->malformed; }
unsigned long tandem_hub_timed_out(const tandem_hub_t *h) { return h->timed_out; }
unsigned long tandem_hub_stalled(const tandem_hub_t *h) { return h->stalled; }

void tandem_hub_stop(tandem_hub_t *h)
{
    if (!h) {
        return;
    }
    tandem_hub_take(h);
    for (int i = 0; i < h->n; ++i) {
        close(h->c[i].fd);
        free(h->c[i].out);
    }
    close(h->lfd);
    close(h->wake[0]);
    close(h->wake[1]);
    free(h);
}
