/* slcan.c - slcan.h */
#include "slcan.h"

int slcan_hexval(char c)
{
    return c >= '0' && c <= '9' ? c - '0' : (c >= 'A' && c <= 'F' ? c - 'A' + 10 : (c >= 'a' && c <= 'f' ? c - 'a' + 10 : -1));
}

uint32_t slcan_format(const hal_can_frame_t *f, char *out)
{
    static const char hex[] = "0123456789ABCDEF";
    uint32_t n = 0;
    out[n++] = 't';
    out[n++] = hex[(f->id >> 8) & 7u];
    out[n++] = hex[(f->id >> 4) & 15u];
    out[n++] = hex[f->id & 15u];
    const uint8_t dlc = f->dlc > 8u ? 8u : f->dlc;
    out[n++] = hex[dlc];
    for (uint8_t k = 0; k < dlc; ++k) {
        out[n++] = hex[f->data[k] >> 4];
        out[n++] = hex[f->data[k] & 15u];
    }
    out[n++] = '\r';
    return n;
}

bool slcan_parse(const char *line, uint32_t len, hal_can_frame_t *f)
{
    if (len < 5u || line[0] != 't') {
        return false;
    }
    int id = 0;
    for (uint32_t k = 1; k <= 3u && id >= 0; ++k) {
        const int v = slcan_hexval(line[k]);
        id = v < 0 ? -1 : id * 16 + v;
    }
    const int dlc = slcan_hexval(line[4]);
    if (id < 0 || id > 0x7FF || dlc < 0 || dlc > 8 || len != 5u + 2u * (uint32_t)dlc) {
        return false;
    }
    hal_can_frame_t g = {0};
    for (int k = 0; k < dlc; ++k) {
        const int hi = slcan_hexval(line[5 + 2 * k]), lo = slcan_hexval(line[6 + 2 * k]);
        if (hi < 0 || lo < 0) {
            return false;
        }
        g.data[k] = (uint8_t)(hi * 16 + lo);
    }
    g.id = (uint32_t)id;
    g.dlc = (uint8_t)dlc;
    *f = g;
    return true;
}
