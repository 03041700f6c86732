#include "socketcand_text.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int socketcand_format_send(char *out, size_t n, const hal_can_frame_t *f)
{
    int k = snprintf(out, n, "< send %03X %X", (unsigned)(f->id & 0x7FFu), (unsigned)f->dlc);
    for (unsigned i = 0; i < f->dlc && i < 8; ++i) {
        k += snprintf(out + k, n - (size_t)k, " %02X", f->data[i]);
    }
    k += snprintf(out + k, n - (size_t)k, " >");
    return k;
}

int socketcand_format_frame(char *out, size_t n, const hal_can_frame_t *f, long sec, long usec)
{
    int k = snprintf(out, n, "< frame %03X %ld.%06ld ", (unsigned)(f->id & 0x7FFu), sec, usec);
    for (unsigned i = 0; i < f->dlc && i < 8; ++i) {
        k += snprintf(out + k, n - (size_t)k, "%02X", f->data[i]);
    }
    k += snprintf(out + k, n - (size_t)k, " >");
    return k;
}

static int blank(char c) { return c == ' ' || c == '\n' || c == '\r'; }

const char *socketcand_skip_blank(const char *s)
{
    while (blank(*s)) {
        ++s;
    }
    return s;
}

/* copy the element without the angle brackets into a NUL-terminated buffer */
static int strip(const char *el, size_t len, char *buf, size_t n)
{
    while (len && blank(*el)) {
        ++el;
        --len;
    }
    if (len < 4 || el[0] != '<' || el[len - 1] != '>' || len - 2 >= n) {
        return 0;
    }
    memcpy(buf, el + 1, len - 2);
    buf[len - 2] = 0;
    return 1;
}

int socketcand_hex_digit(char c)
{
    if (c >= '0' && c <= '9') {
        return c - '0';
    }
    if (c >= 'a' && c <= 'f') {
        return c - 'a' + 10;
    }
    if (c >= 'A' && c <= 'F') {
        return c - 'A' + 10;
    }
    return -1;
}

int socketcand_parse_frame(const char *el, size_t len, hal_can_frame_t *f)
{
    char buf[128], id[16], ts[32], data[64] = "";
    if (!strip(el, len, buf, sizeof buf)) {
        return 0;
    }
    int k = sscanf(buf, " frame %15s %31s %63s", id, ts, data);
    if (k < 2) {
        return 0;
    }
    char *end;
    unsigned long v = strtoul(id, &end, 16);
    if (*end || v > 0x7FF || strlen(id) > 3) {
        return 0;
    }
    size_t dl = strlen(data);
    if (dl % 2 || dl > 16) {
        return 0;
    }
    memset(f, 0, sizeof *f);
    f->id = (uint32_t)v;
    f->dlc = (uint8_t)(dl / 2);
    for (size_t i = 0; i < dl / 2; ++i) {
        int hi = socketcand_hex_digit(data[2 * i]), lo = socketcand_hex_digit(data[2 * i + 1]);
        if (hi < 0 || lo < 0) {
            return 0;
        }
        f->data[i] = (uint8_t)(hi * 16 + lo);
    }
    return 1;
}

int socketcand_parse_send(const char *el, size_t len, hal_can_frame_t *f)
{
    char buf[128];
    if (!strip(el, len, buf, sizeof buf)) {
        return 0;
    }
    char *p = (char *)socketcand_skip_blank(buf);
    if (strncmp(p, "send ", 5) != 0) {
        return 0;
    }
    p += 5;
    char *end;
    unsigned long id = strtoul(p, &end, 16);
    if (end == p || id > 0x7FF) {
        return 0;
    }
    p = end;
    unsigned long dlc = strtoul(p, &end, 16);
    if (end == p || dlc > 8) {
        return 0;
    }
    p = end;
    memset(f, 0, sizeof *f);
    f->id = (uint32_t)id;
    f->dlc = (uint8_t)dlc;
    for (unsigned i = 0; i < dlc; ++i) {
        unsigned long b = strtoul(p, &end, 16);
        if (end == p || b > 255) {
            return 0;
        }
        f->data[i] = (uint8_t)b;
        p = end;
    }
    return *socketcand_skip_blank(p) == 0;
}
