/* tandem_key.c - the bus key file on a host (tandem_key.h). */
#define _GNU_SOURCE
#include "tandem_key.h"

#include <ctype.h>
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

int tandem_key_path(const char *given, char *out, size_t outlen)
{
    const char *env = getenv("TANDEM_KEY"), *xdg = getenv("XDG_CONFIG_HOME"), *home = getenv("HOME");
    int n;
    if (given && *given) {
        n = snprintf(out, outlen, "%s", given);
    } else if (env && *env) {
        n = snprintf(out, outlen, "%s", env);
    } else if (xdg && *xdg) {
        n = snprintf(out, outlen, "%s/tandem/bus.key", xdg);
    } else if (home && *home) {
        n = snprintf(out, outlen, "%s/.config/tandem/bus.key", home);
    } else {
        return -1;
    }
    return n > 0 && (size_t)n < outlen ? 0 : -1;
}

static int fill_random(uint8_t *p, size_t n)
{
    while (n) {
        ssize_t r = getrandom(p, n, 0);
        if (r < 0 && errno == EINTR) {
            continue;
        }
        if (r <= 0) {
            return -1;
        }
        p += r;
        n -= (size_t)r;
    }
    return 0;
}

/* the folders of path, made 0700 where missing */
static void make_dirs(const char *path)
{
    char dir[4096];
    snprintf(dir, sizeof dir, "%s", path);
    for (char *s = dir + 1; *s; ++s) {
        if (*s == '/') {
            *s = 0;
            mkdir(dir, 0700);
            *s = '/';
        }
    }
}

/* a new key written to a private temporary file, then linked to path: the first to link wins */
static int create(const char *path, char *err, size_t errlen)
{
    make_dirs(path);
    char tmp[4200];
    snprintf(tmp, sizeof tmp, "%s.%ld.tmp", path, (long)getpid());
    uint8_t k[TANDEM_KEY_BYTES];
    if (fill_random(k, sizeof k) != 0) {
        snprintf(err, errlen, "no random source for a new key at %s", path);
        return -1;
    }
    int fd = open(tmp, O_WRONLY | O_CREAT | O_EXCL, 0600);
    if (fd < 0) {
        snprintf(err, errlen, "cannot create the key %s: %s", path, strerror(errno));
        return -1;
    }
    char text[2 * TANDEM_KEY_BYTES + 2];
    for (int i = 0; i < TANDEM_KEY_BYTES; ++i) {
        snprintf(text + 2 * i, 3, "%02x", k[i]);
    }
    text[2 * TANDEM_KEY_BYTES] = '\n';
    const ssize_t w = write(fd, text, sizeof text - 1);
    const int synced = fsync(fd);
    close(fd);
    memset(k, 0, sizeof k);
    memset(text, 0, sizeof text);
    if (w != (ssize_t)(sizeof text - 1) || synced != 0) {
        unlink(tmp);
        snprintf(err, errlen, "cannot write the key %s", path);
        return -1;
    }
    const int linked = link(tmp, path);
    const int why = errno;
    unlink(tmp);
    if (linked != 0 && why != EEXIST) {
        snprintf(err, errlen, "cannot create the key %s: %s", path, strerror(why));
        return -1;
    }
    return 0;
}

int tandem_key_load(const char *path, bool make, uint8_t key[TANDEM_KEY_BYTES], char *err, size_t errlen)
{
    if (make && access(path, F_OK) != 0 && create(path, err, errlen) != 0) {
        return -1;
    }
    int fd = open(path, O_RDONLY);
    if (fd < 0) {
        snprintf(err, errlen, "cannot read the bus key %s: %s", path, strerror(errno));
        return -1;
    }
    struct stat st;
    if (fstat(fd, &st) == 0 && (st.st_mode & 077)) {
        close(fd);
        snprintf(err, errlen, "the bus key %s is readable by others (mode %03o): chmod 600 it", path,
                 (unsigned)(st.st_mode & 0777));
        return -1;
    }
    char text[64] = {0};
    const ssize_t n = read(fd, text, sizeof text - 1);
    close(fd);
    int i = 0;
    for (; n >= 2 * TANDEM_KEY_BYTES && i < TANDEM_KEY_BYTES; ++i) {
        const char hi = text[2 * i], lo = text[2 * i + 1];
        if (!isxdigit((unsigned char)hi) || !isxdigit((unsigned char)lo)) {
            break;
        }
        const char two[3] = {hi, lo, 0};
        key[i] = (uint8_t)strtoul(two, NULL, 16);
    }
    bool rest_blank = n >= 2 * TANDEM_KEY_BYTES; /* 32 hex digits, then only white space (a CRLF, a space) */
    for (ssize_t c = 2 * TANDEM_KEY_BYTES; rest_blank && c < n; ++c) {
        rest_blank = isspace((unsigned char)text[c]) != 0;
    }
    memset(text, 0, sizeof text);
    if (i != TANDEM_KEY_BYTES || !rest_blank) {
        snprintf(err, errlen, "the bus key %s is not 32 hex digits", path);
        return -1;
    }
    return 0;
}

uint32_t tandem_key_session(void)
{
    uint32_t s = 0;
    if (fill_random((uint8_t *)&s, sizeof s) != 0) {
        s = (uint32_t)getpid() ^ (uint32_t)time(NULL);
    }
    return s & 0x7FFFFFFFu;
}
