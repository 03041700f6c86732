/* g474_board.c - the STM32G474 under the controller node and the bootloader
 * (board.h): the PLL to 170 MHz, FDCAN1 in classic mode at 1 Mbit/s on PA11
 * and PA12 with filters and bus-off recovery, the independent watchdog.
 * Register names and bits: stm32g4.h (RM0440). */
#include "board.h"
#include "boot.h"
#include "g474_layout.h"
#include "g474_silicon.h"
#include "stm32g4.h"

#define CORE_HZ 170000000u

/* which clock the PLL runs from: the crystal, unless it did not start */
static bool on_crystal;

static void clock_init(void)
{
    /* the bootloader starts the application straight from reset (HSI16), never with the PLL running */
    RCC_APB1ENR1 |= RCC_APB1ENR1_PWREN;
    (void)RCC_APB1ENR1; /* read back: the clock reaches PWR two cycles later */
    PWR_CR5 &= ~PWR_CR5_R1MODE; /* range 1 boost: above 150 MHz */
    while (PWR_CR5 & PWR_CR5_R1MODE) {
    }
    /* 4 wait states at 170 MHz, with prefetch and the caches (the ART accelerator) */
    FLASH_ACR = (FLASH_ACR & ~FLASH_ACR_LATENCY_MASK) | 4u | FLASH_ACR_PRFTEN | FLASH_ACR_ICEN | FLASH_ACR_DCEN;
    while ((FLASH_ACR & FLASH_ACR_LATENCY_MASK) != 4u) {
    }
    /* the crystal (g474_silicon.h: 24 MHz on the NUCLEO-G474RE): CAN at 1 Mbit/s with this bit timing
     * tolerates 0.69 % of clock error, HSI16's +-1 % is more (docs/bootloader.md). Without it (no crystal
     * fitted, a broken one: no HSERDY within about 20 ms) the node runs on HSI16: the bus may see error frames, and says so in no way
     * but those; a board that must run on HSI16 needs another bit timing */
    RCC_CR |= RCC_CR_HSEON;
    for (uint32_t i = 0; i < G474_HSE_START_POLLS && !(RCC_CR & RCC_CR_HSERDY); ++i) {
    }
    on_crystal = (RCC_CR & RCC_CR_HSERDY) != 0u;
    /* HSE / 6 * 85 / 2 or HSI16 / 4 * 85 / 2 = 170 MHz (VCO input 4 MHz, VCO 340 MHz) */
    RCC_PLLCFGR = (on_crystal ? RCC_PLLCFGR_SRC_HSE | RCC_PLLCFGR_M(G474_PLL_M) : RCC_PLLCFGR_SRC_HSI16 | RCC_PLLCFGR_M(4u)) |
                  RCC_PLLCFGR_N(G474_PLL_N) | RCC_PLLCFGR_R_DIV2 | RCC_PLLCFGR_REN;
    RCC_CR |= RCC_CR_PLLON;
    while (!(RCC_CR & RCC_CR_PLLRDY)) { /* the watchdog (started by the bootloader) ends a PLL that never locks */
    }
    /* through AHB / 2 for at least 1 us: the step to more than 80 MHz at once is not allowed */
    RCC_CFGR = (RCC_CFGR & ~RCC_CFGR_HPRE_MASK) | RCC_CFGR_HPRE_DIV2;
    RCC_CFGR = (RCC_CFGR & ~3u) | RCC_CFGR_SW_PLL;
    while ((RCC_CFGR & RCC_CFGR_SWS_MASK) != RCC_CFGR_SWS_PLL) {
    }
    for (volatile uint32_t i = 0; i < 200u; ++i) {
    }
    RCC_CFGR &= ~RCC_CFGR_HPRE_MASK;
}

bool board_tick_is_deadline(void) { return true; }

uint32_t board_core_hz(void) { return CORE_HZ; }

/* frames waiting for a free Tx buffer (the hardware has three) */
#define TXQ 16u
static hal_can_frame_t txq[TXQ];
static uint32_t txq_head, txq_n, dropped, bus_offs;

static bool hw_send(const hal_can_frame_t *f)
{
    const uint32_t fqs = FDCAN_TXFQS;
    if (fqs & FDCAN_TXFQS_TFQF) {
        return false;
    }
    const uint32_t pi = (fqs >> 16) & 3u;
    volatile uint32_t *e = (volatile uint32_t *)(SRAMCAN_TXB + pi * SRAMCAN_ELEMENT);
    e[0] = (f->id & 0x7FFu) << 18;          /* standard id, data frame */
    e[1] = (uint32_t)(f->dlc & 0xFu) << 16; /* classic: no FDF, no BRS */
    e[2] = (uint32_t)f->data[0] | (uint32_t)f->data[1] << 8 | (uint32_t)f->data[2] << 16 | (uint32_t)f->data[3] << 24;
    e[3] = (uint32_t)f->data[4] | (uint32_t)f->data[5] << 8 | (uint32_t)f->data[6] << 16 | (uint32_t)f->data[7] << 24;
    FDCAN_TXBAR = 1u << pi;
    return true;
}

static void drain(void)
{
    while (txq_n && hw_send(&txq[txq_head])) {
        txq_head = (txq_head + 1u) % TXQ;
        --txq_n;
    }
}

bool board_can_send(const hal_can_frame_t *f)
{
    drain();
    if (!txq_n && hw_send(f)) {
        return true;
    }
    if (txq_n == TXQ) {
        ++dropped;
        return false;
    }
    txq[(txq_head + txq_n) % TXQ] = *f;
    ++txq_n;
    return true;
}

uint32_t board_can_dropped(void) { return dropped; }

uint32_t board_can_bus_offs(void) { return bus_offs; }

void board_can_poll(void (*rx)(const hal_can_frame_t *f))
{
    FDCAN_IR = FDCAN_IR_RF0N | FDCAN_IR_TC | FDCAN_IR_BO; /* write 1 to clear */
    if (FDCAN_CCCR & FDCAN_CCCR_INIT) {
        /* bus-off: the controller left the bus and waits. What waits to be sent is stale by the time it
         * is back (a SYNC or more later): cancelled, the queue's frames counted as dropped. Rejoin (after
         * 129 x 11 recessive bits), and wait for INIT to read 0 so that the next poll does not count it
         * again. TXBCR cancels the three hardware buffers */
        ++bus_offs;
        FDCAN_TXBCR = 7u;
        dropped += txq_n;
        txq_n = 0;
        FDCAN_CCCR &= ~FDCAN_CCCR_INIT;
        for (uint32_t i = 0; i < 1000u && (FDCAN_CCCR & FDCAN_CCCR_INIT); ++i) {
        }
    }
    drain();
    while (FDCAN_RXF0S & 0xFu) {           /* F0FL: the fill level */
        const uint32_t gi = (FDCAN_RXF0S >> 8) & 3u;
        const volatile uint32_t *e = (const volatile uint32_t *)(SRAMCAN_RF0 + gi * SRAMCAN_ELEMENT);
        const uint32_t w0 = e[0], w1 = e[1], d0 = e[2], d1 = e[3];
        FDCAN_RXF0A = gi;
        if (w0 & (3u << 29)) {
            continue; /* extended or remote: not this bus's */
        }
        hal_can_frame_t f = {.id = (w0 >> 18) & 0x7FFu, .dlc = (uint8_t)((w1 >> 16) & 0xFu)};
        if (f.dlc > 8u) {
            f.dlc = 8u; /* a classic frame's DLC 9 to 15 means 8 bytes (ISO 11898-1) */
        }
        for (uint32_t k = 0; k < 4u; ++k) {
            f.data[k] = (uint8_t)(d0 >> (8u * k));
            f.data[4u + k] = (uint8_t)(d1 >> (8u * k));
        }
        rx(&f);
    }
}

static void can_init(const uint32_t *ids, uint32_t n, bool irq)
{
    RCC_AHB2ENR |= RCC_AHB2ENR_GPIOAEN;
    RCC_APB1ENR1 |= RCC_APB1ENR1_FDCANEN;
    RCC_CCIPR = (RCC_CCIPR & ~RCC_CCIPR_FDCANSEL_MASK) | RCC_CCIPR_FDCANSEL_PCLK1;
    /* PA11, PA12: alternate function 9, high speed */
    GPIOA_MODER = (GPIOA_MODER & ~(0xFu << 22)) | (0xAu << 22);
    GPIOA_OSPEEDR |= 0xFu << 22;
    GPIOA_AFRH = (GPIOA_AFRH & ~(0xFFu << 12)) | (0x99u << 12);
    FDCAN_CCCR |= FDCAN_CCCR_INIT;
    while (!(FDCAN_CCCR & FDCAN_CCCR_INIT)) {
    }
    FDCAN_CCCR |= FDCAN_CCCR_CCE; /* classic CAN: FDOE and BRSE stay clear */
    /* 170 MHz / 10 = 17 MHz: 17 time quanta a bit, 1 + 13 + 3, sampled at 82 %, SJW 3 (g474_silicon.h;
     * its tolerance checked in tests/unit/test_boot_silicon.cpp) */
    FDCAN_NBTP = G474_FDCAN_NBTP;
    for (uint32_t a = SRAMCAN_BASE; a < SRAMCAN_BASE + 0x350u; a += 4u) {
        REG(a) = 0;
    }
    /* dual-id standard filters into Rx FIFO 0; everything else rejected */
    const uint32_t n_filters = (n + 1u) / 2u > 28u ? 28u : (n + 1u) / 2u;
    for (uint32_t k = 0; k < n_filters; ++k) {
        const uint32_t a = ids[2u * k], b = 2u * k + 1u < n ? ids[2u * k + 1u] : a;
        REG(SRAMCAN_FLS + 4u * k) = (1u << 30) | (1u << 27) | (a & 0x7FFu) << 16 | (b & 0x7FFu);
    }
    FDCAN_RXGFC = FDCAN_RXGFC_LSS(n_filters) | FDCAN_RXGFC_ANFS_REJECT | FDCAN_RXGFC_ANFE_REJECT | FDCAN_RXGFC_RRFS |
                  FDCAN_RXGFC_RRFE;
    FDCAN_CCCR &= ~FDCAN_CCCR_INIT;
    while (FDCAN_CCCR & FDCAN_CCCR_INIT) {
    }
    if (!irq) {
        return; /* polled */
    }
    FDCAN_IE = FDCAN_IR_RF0N | FDCAN_IR_TC | FDCAN_IR_BO; /* all on interrupt line 0 (ILS 0) */
    FDCAN_ILS = 0;
    FDCAN_TXBTIE = 7u;
    FDCAN_ILE = 1u;
    NVIC_IPR_BYTE(FDCAN1_IT0_IRQN) = BOARD_NODE_PRIORITY;
    NVIC_ISER0 = 1u << FDCAN1_IT0_IRQN;
}

void board_init(const uint32_t *ids, uint32_t n_ids, bool irq)
{
    clock_init();
    can_init(ids, n_ids, irq);
}

void board_watchdog_start(uint32_t timeout_ms)
{
    IWDG_KR = 0xCCCCu; /* start (LSI on) */
    IWDG_KR = 0x5555u; /* unlock PR and RLR */
    IWDG_PR = 0;       /* LSI / 4: 8 kHz */
    const uint32_t reload = timeout_ms * 8u;
    IWDG_RLR = reload > 0xFFFu ? 0xFFFu : reload;
    while (IWDG_SR) {
    }
    IWDG_KR = 0xAAAAu;
}

void board_watchdog_kick(void) { IWDG_KR = 0xAAAAu; }

void board_reset(void)
{
    __asm volatile("dsb");
    SCB_AIRCR = 0x05FA0004u; /* VECTKEY, SYSRESETREQ */
    for (;;) {
    }
}

/* a fault resets the board (the bootloader then decides what runs: boot.h's tries), never spins */
void HardFault_Handler(void) { board_reset(); }
void MemManage_Handler(void) { board_reset(); }
void BusFault_Handler(void) { board_reset(); }
void UsageFault_Handler(void) { board_reset(); }

volatile uint32_t g474_ecc_errors;

/* The NMI: a flash read with two bits wrong in a double word (ECCD), which a power cut inside an erase or
 * a programming leaves: cleared and counted, so that the read that caused it fails (g474_flash.c) and the
 * bootloader stays in charge; any other NMI resets */
void NMI_Handler(void)
{
    if (FLASH_ECCR & FLASH_ECCR_ECCD) {
        FLASH_ECCR = FLASH_ECCR_ECCD; /* write 1 to clear */
        ++g474_ecc_errors;
        return;
    }
    board_reset();
}

int g474_flash_read(uint32_t addr, uint8_t *d, uint32_t n)
{
    const uint32_t before = g474_ecc_errors;
    for (uint32_t k = 0; k < n; ++k) {
        d[k] = *(const volatile uint8_t *)(addr + k); /* memory-mapped */
    }
    __asm volatile("dsb\n\tisb" : : : "memory"); /* the last load's NMI taken before the count is read */
    return g474_ecc_errors == before ? 0 : -1;
}

/* the key slot read as the bootloader reads it: memory-mapped (g474_layout.h) */
static int slot_read(void *ctx, uint32_t addr, uint8_t *d, uint32_t n)
{
    (void)ctx;
    return g474_flash_read(addr, d, n);
}

bool board_bus_key(uint8_t key[16])
{
    const boot_flash_t slot = {.read = slot_read, .key_addr = BOOT_G474_KEY_ADDR};
    return boot_key_read(&slot, key);
}
