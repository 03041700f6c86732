/* lan9118.c - lan9118.h: the registers and FIFO formats of SMSC's LAN9118 data sheet (rev. 1.5), 32-bit
 * bus. What it leaves alone: the PHY (its reset defaults, auto-negotiation on: QEMU's link is up at once, a
 * real board's comes up some seconds after reset, and a frame sent before goes nowhere), flow control, the
 * checksum offload, the general-purpose timer, the EEPROM (the caller gives the MAC address). */
#include "lan9118.h"

#define R(base, off) (*(volatile uint32_t *)((base) + (off)))
#define RX_DATA 0x00u
#define TX_DATA 0x20u
#define RX_STATUS 0x40u
#define BYTE_TEST 0x64u /* reads 0x87654321 whatever the bus's byte order */
#define IRQ_CFG 0x54u
#define INT_STS 0x58u
#define INT_EN 0x5Cu
#define FIFO_INT 0x68u
#define TX_CFG 0x70u
#define HW_CFG 0x74u
#define RX_FIFO_INF 0x7Cu
#define TX_FIFO_INF 0x80u
#define PMT_CTRL 0x84u
#define MAC_CSR_CMD 0xA4u
#define MAC_CSR_DATA 0xA8u

#define IRQ_EN (1u << 8)
#define IRQ_POL_HIGH (1u << 4)
#define IRQ_PUSH_PULL (1u << 0)
#define RSFL_INT (1u << 3) /* the receive status FIFO above its level (FIFO_INT's low byte: 0, any frame) */
#define TX_ON (1u << 1)
#define TXSAO (1u << 2) /* the transmit status FIFO may overrun: nobody reads it, and full it would stop sending */
#define HW_SRST (1u << 0)
#define PMT_READY (1u << 0)
#define CSR_BUSY (1u << 31)
#define MAC_CR 1u
#define MAC_ADDRH 2u
#define MAC_ADDRL 3u
#define MAC_CR_TXEN (1u << 3)
#define MAC_CR_RXEN (1u << 2)
#define MAC_CR_FDPX (1u << 20)
#define RXS_ERROR (1u << 15) /* the status's error summary: CRC, runt, too long, collision, MII */
#define TXA_FIRST (1u << 13)
#define TXA_LAST (1u << 12)
#define SPINS 100000u /* the data sheet's reset takes microseconds; a controller that never comes back is absent */

/* the data sheet's read-after-write rule: a register just written may not read back at once; a read of
 * BYTE_TEST (harmless) spaces the next access out (QEMU's model needs none) */
static void settle(uint32_t base) { (void)R(base, BYTE_TEST); }

static bool mac_write(uint32_t base, uint32_t reg, uint32_t value)
{
    for (uint32_t k = 0; R(base, MAC_CSR_CMD) & CSR_BUSY; ++k) {
        if (k == SPINS) {
            return false;
        }
    }
    R(base, MAC_CSR_DATA) = value;
    R(base, MAC_CSR_CMD) = CSR_BUSY | reg; /* write (R/nW clear) */
    settle(base);
    for (uint32_t k = 0; R(base, MAC_CSR_CMD) & CSR_BUSY; ++k) {
        if (k == SPINS) {
            return false;
        }
    }
    return true;
}

bool lan9118_init(uint32_t base, const uint8_t mac[6])
{
    if (R(base, BYTE_TEST) != 0x87654321u) {
        return false;
    }
    R(base, HW_CFG) = HW_SRST;
    settle(base);
    for (uint32_t k = 0; (R(base, HW_CFG) & HW_SRST) || !(R(base, PMT_CTRL) & PMT_READY); ++k) {
        if (k == SPINS) {
            return false;
        }
    }
    R(base, INT_EN) = 0;
    R(base, INT_STS) = 0xFFFFFFFFu;
    R(base, FIFO_INT) = 0x48000000u; /* the reset value: the receive status level 0 */
    R(base, TX_CFG) = TX_ON | TXSAO;
    const bool mac_set = mac_write(base, MAC_ADDRL, (uint32_t)mac[0] | (uint32_t)mac[1] << 8 |
                                                        (uint32_t)mac[2] << 16 | (uint32_t)mac[3] << 24) &&
                         mac_write(base, MAC_ADDRH, (uint32_t)mac[4] | (uint32_t)mac[5] << 8) &&
                         /* its own address and broadcast (the reset's promiscuous mode off) */
                         mac_write(base, MAC_CR, MAC_CR_TXEN | MAC_CR_RXEN | MAC_CR_FDPX);
    if (!mac_set) {
        return false;
    }
    R(base, IRQ_CFG) = IRQ_EN | IRQ_POL_HIGH | IRQ_PUSH_PULL; /* (at reset the line is active low: asserted) */
    R(base, INT_EN) = RSFL_INT;
    return true;
}

bool lan9118_send(uint32_t base, const uint8_t *frame, uint32_t len)
{
    /* the FIFO takes whole words: the frame's, rounded up, and the two commands */
    if (len < 14u || len > LAN9118_MTU || (R(base, TX_FIFO_INF) & 0xFFFFu) < ((len + 3u) & ~3u) + 8u) {
        return false;
    }
    R(base, TX_DATA) = TXA_FIRST | TXA_LAST | len; /* command A: one buffer, the whole frame, word aligned */
    R(base, TX_DATA) = len;                         /* command B: its tag 0, the frame's length */
    const uint32_t whole = len & ~3u;
    for (uint32_t i = 0; i < whole; i += 4u) { /* the FIFO's words are little-endian, as the core's loads */
        uint32_t w;
        __builtin_memcpy(&w, frame + i, 4u);
        R(base, TX_DATA) = w;
    }
    if (whole < len) {
        uint32_t w = 0;
        for (uint32_t b = 0; whole + b < len; ++b) {
            w |= (uint32_t)frame[whole + b] << (8u * b);
        }
        R(base, TX_DATA) = w;
    }
    return true;
}

int32_t lan9118_recv(uint32_t base, uint8_t *buf, uint32_t cap)
{
    if (((R(base, RX_FIFO_INF) >> 16) & 0xFFu) == 0) {
        return 0;
    }
    const uint32_t status = R(base, RX_STATUS);
    const uint32_t with_crc = (status >> 16) & 0x3FFFu;
    const uint32_t len = with_crc >= 4u ? with_crc - 4u : 0u;
    const bool keep = !(status & RXS_ERROR) && len <= cap && len >= 14u;
    for (uint32_t i = 0; i < with_crc; i += 4u) { /* every word is read, a frame dropped too */
        const uint32_t w = R(base, RX_DATA);
        if (keep && i + 4u <= len) {
            __builtin_memcpy(buf + i, &w, 4u);
        } else {
            for (uint32_t b = 0; keep && b < 4u && i + b < len; ++b) {
                buf[i + b] = (uint8_t)(w >> (8u * b));
            }
        }
    }
    return keep ? (int32_t)len : -1;
}

void lan9118_ack(uint32_t base) { R(base, INT_STS) = RSFL_INT; }
