/* proto_pack MESSAGE v1 v2 ...: pack raw signal values (in DBC order) with the
 * generated C code and print the bytes as hex, for the C-vs-Python test. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tandem_proto.h"

static long a(char **v, int i) { return strtol(v[i], NULL, 0); }

static void hex(const uint8_t *b, int n)
{
    for (int i = 0; i < n; ++i) {
        printf("%02x", b[i]);
    }
    printf("\n");
}

int main(int argc, char **argv)
{
    uint8_t b[8];
    int n = -1;
    if (argc < 2) {
        return 2;
    }
    const char *m = argv[1];
    if (!strcmp(m, "DRIVE1_FB") && argc == 10) {
        struct tandem_proto_drive1_fb_t s = {.enc_counts = (int32_t)a(argv, 2), .velocity = (int16_t)a(argv, 3),
                                             .current = (int16_t)a(argv, 4), .enabled = (uint8_t)a(argv, 5),
                                             .timeout = (uint8_t)a(argv, 6), .limited = (uint8_t)a(argv, 7),
                                             .fault = (uint8_t)a(argv, 8), .alive = (uint8_t)a(argv, 9)};
        n = tandem_proto_drive1_fb_pack(b, &s, sizeof b);
    } else if (!strcmp(m, "SENSORS") && argc == 9) {
        struct tandem_proto_sensors_t s = {.defl1 = (int16_t)a(argv, 2), .defl2 = (int16_t)a(argv, 3),
                                           .payload_pos = (int32_t)a(argv, 4), .payload_present = (uint8_t)a(argv, 5),
                                           .defl_ok = (uint8_t)a(argv, 6), .pos_ok = (uint8_t)a(argv, 7),
                                           .alive = (uint8_t)a(argv, 8)};
        n = tandem_proto_sensors_pack(b, &s, sizeof b);
    } else if (!strcmp(m, "DRIVE_CMD") && argc == 9) {
        struct tandem_proto_drive_cmd_t s = {(int16_t)a(argv, 2), (int16_t)a(argv, 3), (uint8_t)a(argv, 4),
                                             (uint8_t)a(argv, 5), (uint8_t)a(argv, 6), (uint8_t)a(argv, 7),
                                             (uint8_t)a(argv, 8)};
        n = tandem_proto_drive_cmd_pack(b, &s, sizeof b);
    } else if (!strcmp(m, "HOST_CMD") && argc == 8) {
        struct tandem_proto_host_cmd_t s = {(uint8_t)a(argv, 2), (uint8_t)a(argv, 3), (uint8_t)a(argv, 4),
                                            (int8_t)a(argv, 5), (int32_t)a(argv, 6), (uint8_t)a(argv, 7)};
        n = tandem_proto_host_cmd_pack(b, &s, sizeof b);
    } else if (!strcmp(m, "TELEMETRY") && argc == 8) {
        struct tandem_proto_telemetry_t s = {(int16_t)a(argv, 2), (int16_t)a(argv, 3), (int16_t)a(argv, 4),
                                             (uint8_t)a(argv, 5), (uint8_t)a(argv, 6), (uint8_t)a(argv, 7)};
        n = tandem_proto_telemetry_pack(b, &s, sizeof b);
    }
    if (n < 0) {
        fprintf(stderr, "proto_pack: unknown message or wrong number of values\n");
        return 2;
    }
    hex(b, n);
    return 0;
}
