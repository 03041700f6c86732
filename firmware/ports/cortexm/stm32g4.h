/* stm32g4.h - the STM32G474's registers this port uses, and nothing else
 * (addresses and bits from ST's reference manual RM0440). */
#ifndef STM32G4_H
#define STM32G4_H

#include <stdint.h>

#define REG(addr) (*(volatile uint32_t *)(addr))

/* RCC: clocks and resets */
#define RCC_BASE 0x40021000u
#define RCC_CR REG(RCC_BASE + 0x00u)
#define RCC_CR_HSION (1u << 8)
#define RCC_CR_HSIRDY (1u << 10)
#define RCC_CR_HSEON (1u << 16)
#define RCC_CR_HSERDY (1u << 17)
#define RCC_CR_PLLON (1u << 24)
#define RCC_CR_PLLRDY (1u << 25)
#define RCC_CFGR REG(RCC_BASE + 0x08u)
#define RCC_CFGR_SW_PLL 3u       /* SW[1:0] */
#define RCC_CFGR_SWS_MASK (3u << 2)
#define RCC_CFGR_SWS_PLL (3u << 2)
#define RCC_CFGR_HPRE_MASK (0xFu << 4)
#define RCC_CFGR_HPRE_DIV2 (8u << 4)
#define RCC_PLLCFGR REG(RCC_BASE + 0x0Cu)
#define RCC_PLLCFGR_SRC_HSI16 2u /* PLLSRC[1:0] */
#define RCC_PLLCFGR_SRC_HSE 3u
#define RCC_PLLCFGR_M(m) (((m) - 1u) << 4)
#define RCC_PLLCFGR_N(n) ((n) << 8)
#define RCC_PLLCFGR_REN (1u << 24)
#define RCC_PLLCFGR_R_DIV2 (0u << 25)
#define RCC_AHB2ENR REG(RCC_BASE + 0x4Cu)
#define RCC_AHB2ENR_GPIOAEN (1u << 0)
#define RCC_APB1ENR1 REG(RCC_BASE + 0x58u)
#define RCC_APB1ENR1_FDCANEN (1u << 25)
#define RCC_APB1ENR1_PWREN (1u << 28)
#define RCC_CCIPR REG(RCC_BASE + 0x88u)
#define RCC_CSR REG(RCC_BASE + 0x94u)
#define RCC_CSR_RMVF (1u << 23)    /* write 1: clear the reset flags */
#define RCC_CSR_BORRSTF (1u << 27) /* a power-on (or brown-out) reset */
#define RCC_CCIPR_FDCANSEL_MASK (3u << 24)
#define RCC_CCIPR_FDCANSEL_PCLK1 (2u << 24)

/* PWR: the core voltage range (boost mode above 150 MHz) */
#define PWR_BASE 0x40007000u
#define PWR_CR5 REG(PWR_BASE + 0x80u)
#define PWR_CR5_R1MODE (1u << 8) /* 1: normal, 0: boost */

/* FLASH: wait states, and the interface that erases and programs it */
#define FLASH_BASE_R 0x40022000u
#define FLASH_ACR REG(FLASH_BASE_R + 0x00u)
#define FLASH_ACR_LATENCY_MASK 0xFu
#define FLASH_ACR_PRFTEN (1u << 8)
#define FLASH_ACR_ICEN (1u << 9)
#define FLASH_ACR_DCEN (1u << 10)
#define FLASH_ACR_ICRST (1u << 11)
#define FLASH_ACR_DCRST (1u << 12)
#define FLASH_KEYR REG(FLASH_BASE_R + 0x08u)
#define FLASH_KEY1 0x45670123u
#define FLASH_KEY2 0xCDEF89ABu
#define FLASH_SR REG(FLASH_BASE_R + 0x10u)
#define FLASH_SR_EOP (1u << 0)
#define FLASH_SR_ERRORS 0xC3FAu  /* OPERR PROGERR WRPERR PGAERR SIZERR PGSERR MISERR FASTERR RDERR OPTVERR */
#define FLASH_SR_BSY (1u << 16)
#define FLASH_CR REG(FLASH_BASE_R + 0x14u)
#define FLASH_CR_PG (1u << 0)
#define FLASH_CR_PER (1u << 1)
#define FLASH_CR_PNB(p) ((p) << 3)  /* PNB[9:3]: the page in its bank */
#define FLASH_CR_BKER (1u << 11)
#define FLASH_CR_STRT (1u << 16)
#define FLASH_CR_LOCK (1u << 31)
#define FLASH_ECCR REG(FLASH_BASE_R + 0x18u)
#define FLASH_ECCR_ECCD (1u << 31) /* two bits wrong in a double word read: raises the NMI; write 1 to clear */
#define FLASH_OPTR REG(FLASH_BASE_R + 0x20u)
#define FLASH_OPTR_DBANK (1u << 22) /* 1: two banks of 2 KiB pages (the default) */

/* the flash size in KiB, from the factory (a 16-bit word in system memory) */
#define FLASHSIZE_KIB (*(const volatile uint16_t *)0x1FFF75E0u)

/* GPIOA: PA11 FDCAN1_RX, PA12 FDCAN1_TX (alternate function 9) */
#define GPIOA_BASE 0x48000000u
#define GPIOA_MODER REG(GPIOA_BASE + 0x00u)
#define GPIOA_OSPEEDR REG(GPIOA_BASE + 0x08u)
#define GPIOA_AFRH REG(GPIOA_BASE + 0x24u)

/* FDCAN1 and its message RAM (fixed layout: 28 standard filters, 8 extended,
 * two Rx FIFOs of 3, a Tx event FIFO of 3, 3 Tx buffers; 18-word elements) */
#define FDCAN1_BASE 0x40006400u
#define FDCAN_CCCR REG(FDCAN1_BASE + 0x018u)
#define FDCAN_CCCR_INIT (1u << 0)
#define FDCAN_CCCR_CCE (1u << 1)
#define FDCAN_NBTP REG(FDCAN1_BASE + 0x01Cu)
#define FDCAN_ECR REG(FDCAN1_BASE + 0x040u)
#define FDCAN_PSR REG(FDCAN1_BASE + 0x044u)
#define FDCAN_IR REG(FDCAN1_BASE + 0x050u)
#define FDCAN_IE REG(FDCAN1_BASE + 0x054u)
#define FDCAN_ILS REG(FDCAN1_BASE + 0x058u)
#define FDCAN_ILE REG(FDCAN1_BASE + 0x05Cu)
#define FDCAN_IR_RF0N (1u << 0)
#define FDCAN_IR_TC (1u << 7)
#define FDCAN_IR_BO (1u << 19) /* bus-off status changed */
#define FDCAN_RXGFC REG(FDCAN1_BASE + 0x080u)
#define FDCAN_RXGFC_LSS(n) ((n) << 16)
#define FDCAN_RXGFC_ANFS_REJECT (2u << 4)
#define FDCAN_RXGFC_ANFE_REJECT (2u << 2)
#define FDCAN_RXGFC_RRFS (1u << 1)
#define FDCAN_RXGFC_RRFE (1u << 0)
#define FDCAN_RXF0S REG(FDCAN1_BASE + 0x090u)
#define FDCAN_RXF0A REG(FDCAN1_BASE + 0x094u)
#define FDCAN_TXBC REG(FDCAN1_BASE + 0x0C0u)
#define FDCAN_TXFQS REG(FDCAN1_BASE + 0x0C4u)
#define FDCAN_TXFQS_TFQF (1u << 21)
#define FDCAN_TXBAR REG(FDCAN1_BASE + 0x0CCu)
#define FDCAN_TXBCR REG(FDCAN1_BASE + 0x0D0u) /* cancel pending transmissions */
#define FDCAN_TXBTIE REG(FDCAN1_BASE + 0x0DCu)
#define SRAMCAN_BASE 0x4000A400u
#define SRAMCAN_FLS (SRAMCAN_BASE + 0x000u) /* standard filters, a word each */
#define SRAMCAN_RF0 (SRAMCAN_BASE + 0x0B0u) /* Rx FIFO 0 */
#define SRAMCAN_TXB (SRAMCAN_BASE + 0x278u) /* Tx buffers */
#define SRAMCAN_ELEMENT 72u                  /* bytes: 2 header words and 64 data bytes */
#define FDCAN1_IT0_IRQN 21u

/* IWDG: the independent watchdog on the 32 kHz LSI */
#define IWDG_BASE 0x40003000u
#define IWDG_KR REG(IWDG_BASE + 0x00u)
#define IWDG_PR REG(IWDG_BASE + 0x04u)
#define IWDG_RLR REG(IWDG_BASE + 0x08u)
#define IWDG_SR REG(IWDG_BASE + 0x0Cu)

#include "cortexm_core.h" /* the core (ARMv7-M): SysTick, NVIC, the system control block */

#endif
