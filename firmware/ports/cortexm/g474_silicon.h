/* g474_silicon.h - what the STM32G474's silicon does, in figures (datasheet DS12288, RM0440), and the
 * settings Tandem derives from them: one definition for the board code (g474_board.c, g474_flash.c,
 * boot_g474.c), its host model (ports/sim/sim_flash.c: flash timings, ECC, the watchdog on the LSI)
 * and the tests that check the one against the other (tests/unit/test_boot_silicon.cpp). */
#ifndef G474_SILICON_H
#define G474_SILICON_H

/* flash: a 2 KiB page erases in 22.02 ms (typ) / 24.47 ms (max); a double word (64 bits and its 8 ECC
 * bits) programs in 81.7 us / 90.8 us. The CPU stalls while it fetches from the bank being written:
 * the bootloader runs from bank 1, as do the application's first 224 KiB. */
#define G474_ERASE_PAGE_US_TYP 22020u
#define G474_ERASE_PAGE_US_MAX 24470u
#define G474_PROGRAM_DW_NS_TYP 81700u
#define G474_PROGRAM_DW_NS_MAX 90800u
/* the CPU's CRC-32 of a byte read back (boot_crc32's nibble table, ~20 cycles): at 16 MHz (HSI16, the
 * bootloader's clock) and at 170 MHz */
#define G474_CRC_BYTE_NS_16MHZ 1250u
#define G474_CRC_BYTE_NS_170MHZ 118u
/* the flash size in KiB, as the chip reports it (a 16-bit word: RM0440 "Flash size data register") */
#define G474_FLASHSIZE_ADDR 0x1FFF75E0u

/* the LSI that clocks the independent watchdog: 32 kHz nominal, 29.5 to 34 kHz over voltage and
 * temperature; the bootloader's watchdog runs at LSI / 4 with a reload of 8 per millisecond (nominal) */
#define G474_LSI_HZ_NOMINAL 32000u
#define G474_LSI_HZ_MIN 29500u
#define G474_LSI_HZ_MAX 34000u
#define G474_IWDG_PRESCALER 4u
#define G474_BOOT_WATCHDOG_MS 500u /* nominal: 470 ms at the LSI's fast end */

/* the clocks: HSE from the NUCLEO-G474RE's 24 MHz crystal (ST-LINK MCO or X3), / 6 * 85 / 2 = 170 MHz;
 * FDCAN1 on PCLK1 (170 MHz) / 10 = 17 MHz, 17 time quanta a bit: 1 sync + 13 (prop + phase 1) + 3
 * (phase 2), SJW 3, sampled at 82.4 % (1 Mbit/s). The register fields are one less than each value. */
#define G474_HSE_HZ 24000000u
#define G474_PLL_M 6u
#define G474_PLL_N 85u
#define G474_HSE_START_POLLS 50000u /* ~20 ms of polls at 16 MHz, ten times the crystal's 2 ms start-up */
#define G474_FDCAN_NBRP 10u
#define G474_FDCAN_NTSEG1 13u
#define G474_FDCAN_NTSEG2 3u
#define G474_FDCAN_NSJW 3u
#define G474_FDCAN_NBTP                                                                                      \
    (((G474_FDCAN_NSJW - 1u) << 25) | ((G474_FDCAN_NBRP - 1u) << 16) | ((G474_FDCAN_NTSEG1 - 1u) << 8) |    \
     (G474_FDCAN_NTSEG2 - 1u))
/* what a clock source may be off by, in parts per million: a crystal (with its ageing and temperature)
 * and HSI16 (datasheet: +-1 % over temperature) */
#define G474_HSE_PPM 100u
#define G474_HSI16_PPM 10000u

#endif
