/* cortexm_core.h - the Cortex-M core's own registers every board has (ARMv7-M; the ARMv6-M subset at
 * the same addresses): SysTick, the NVIC, the system control block. */
#ifndef CORTEXM_CORE_H
#define CORTEXM_CORE_H

#include <stdint.h>

#ifndef REG
#define REG(addr) (*(volatile uint32_t *)(addr))
#endif

/* the core (ARMv7-M): SysTick, NVIC, the system control block */
#define SYST_CSR REG(0xE000E010u)
#define SYST_RVR REG(0xE000E014u)
#define SYST_CVR REG(0xE000E018u)
#define NVIC_ISER0 REG(0xE000E100u)
#define NVIC_IPR_BYTE(n) (*(volatile uint8_t *)(0xE000E400u + (n)))
#define SCB_VTOR REG(0xE000ED08u)
#define SCB_AIRCR REG(0xE000ED0Cu)
#define SCB_SHPR3 REG(0xE000ED20u)

#endif
