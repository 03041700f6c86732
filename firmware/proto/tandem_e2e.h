/* tandem_e2e.h - end-to-end protection of DRIVE_CMD (tandem.dbc: its crc
 * signal). The drives obey a command only if its crc is the CRC-8 of the
 * data id 0x0200 (two bytes, high first), the full SYNC counter the command
 * answers, and the frame's bytes 0-4: a node that does not follow the SYNC,
 * or does not know the scheme (a stray tool, a replay of an old capture),
 * sends commands that fail it. The CRC is SAE J1850's (polynomial 0x1D,
 * initial value and final XOR 0xFF), as in AUTOSAR's E2E profile 1; check
 * value of "123456789": 0x4B. C99, no tables: 8 shifts a byte. */
#ifndef TANDEM_E2E_H
#define TANDEM_E2E_H

#include <stddef.h>
#include <stdint.h>

#define TANDEM_E2E_DRIVE_CMD_DATA_ID 0x0200u

static inline uint8_t tandem_e2e_crc8_update(uint8_t crc, const uint8_t *p, size_t n)
{
    for (size_t i = 0; i < n; ++i) {
        crc ^= p[i];
        for (int b = 0; b < 8; ++b) {
            crc = (uint8_t)((crc & 0x80u) ? (uint8_t)(crc << 1) ^ 0x1Du : (uint8_t)(crc << 1));
        }
    }
    return crc;
}

static inline uint8_t tandem_e2e_crc8(const uint8_t *p, size_t n)
{
    return (uint8_t)(tandem_e2e_crc8_update(0xFFu, p, n) ^ 0xFFu);
}

/* the crc byte of a DRIVE_CMD whose bytes 0-4 are `data`, answering SYNC counter `sync` */
static inline uint8_t tandem_e2e_drive_cmd(const uint8_t data[5], uint8_t sync)
{
    const uint8_t head[3] = {(uint8_t)(TANDEM_E2E_DRIVE_CMD_DATA_ID >> 8), (uint8_t)TANDEM_E2E_DRIVE_CMD_DATA_ID, sync};
    return (uint8_t)(tandem_e2e_crc8_update(tandem_e2e_crc8_update(0xFFu, head, 3), data, 5) ^ 0xFFu);
}

#endif
