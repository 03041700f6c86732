/* libFuzzer target: the socketcand text codec (the hub's and the transports'
 * parser of "< send ... >" and "< frame ... >" elements) on any bytes; what it
 * accepts must format back into an element it accepts again, unchanged. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "socketcand_text.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    hal_can_frame_t f, g;
    if (socketcand_parse_send((const char *)data, size, &f)) {
        char out[96];
        const int n = socketcand_format_send(out, sizeof out, &f);
        if (n <= 0 || !socketcand_parse_send(out, (size_t)n, &g) || g.id != f.id || g.dlc != f.dlc ||
            memcmp(g.data, f.data, f.dlc) != 0) {
            abort();
        }
    }
    if (socketcand_parse_frame((const char *)data, size, &f)) {
        char out[128];
        const int n = socketcand_format_frame(out, sizeof out, &f, 1700000000L, 123456L);
        if (n <= 0 || !socketcand_parse_frame(out, (size_t)n, &g) || g.id != f.id || g.dlc != f.dlc ||
            memcmp(g.data, f.data, f.dlc) != 0) {
            abort();
        }
    }
    return 0;
}
