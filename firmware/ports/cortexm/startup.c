/* startup.c - Cortex-M reset and vector table: copy .data from flash, zero
 * .bss, enable the FPU where there is one, call main. Only the core's
 * exceptions and SysTick have handlers; every other vector traps. */
#include <stdint.h>

#include "image_header.h"

#ifndef TANDEM_IMAGE_BOARD
#error "TANDEM_IMAGE_BOARD: the board this image is for (image_header.h), from the build"
#endif

extern uint32_t _stack_top, _data_load, _data_start, _data_end, _bss_start, _bss_end;
int main(void);

void Reset_Handler(void);
void Default_Handler(void);

void Default_Handler(void)
{
    for (;;) {
    }
}

/* what a port does not define traps */
void SysTick_Handler(void) __attribute__((weak, alias("Default_Handler")));
void FDCAN1_IT0_IRQHandler(void) __attribute__((weak, alias("Default_Handler")));

#define VECTORS (16 + 22) /* the core's, then the device's up to FDCAN1_IT0 (21 on the G474) */
__attribute__((section(".vectors"), used)) static void (*const vectors[VECTORS])(void);

void Reset_Handler(void)
{
#if defined(__ARM_ARCH_7EM__)
    /* VTOR: this image's vector table, wherever it was linked (behind the bootloader on the g474) */
    *(volatile uint32_t *)0xE000ED08u = (uint32_t)(uintptr_t)vectors;
#endif
    const uint32_t *src = &_data_load;
    for (uint32_t *dst = &_data_start; dst < &_data_end;) {
        *dst++ = *src++;
    }
    for (uint32_t *dst = &_bss_start; dst < &_bss_end;) {
        *dst++ = 0;
    }
#if defined(__ARM_FP)
    /* CPACR: full access to CP10 and CP11 (the FPU) before any float instruction */
    *(volatile uint32_t *)0xE000ED88u |= (0xFu << 20);
    __asm volatile("dsb\n\tisb");
#endif
    (void)main();
    for (;;) {
    }
}

/* what the image says of itself (image_header.h): right after the vector table, which points at it */
__attribute__((section(".image_header"), used)) static const tandem_image_header_t header = {
    TANDEM_IMAGE_MAGIC, TANDEM_IMAGE_BOARD, (uint32_t)(uintptr_t)vectors, TANDEM_IMAGE_VERSION};

/* the core's exceptions (0-15), then the device's interrupts: those a driver
 * uses have handlers, the others trap; entry 7 (reserved by the core) points at the image's header */
__attribute__((section(".vectors"), used)) static void (*const vectors[VECTORS])(void) = {
    (void (*)(void))(uintptr_t)&_stack_top,
    Reset_Handler,
    Default_Handler, /* NMI */
    Default_Handler, /* HardFault */
    Default_Handler, /* MemManage */
    Default_Handler, /* BusFault */
    Default_Handler, /* UsageFault */
    (void (*)(void))(uintptr_t)&header, 0, 0, 0,
    Default_Handler, /* SVCall */
    Default_Handler, /* DebugMon */
    0,
    Default_Handler, /* PendSV */
    SysTick_Handler,
    [16 ... 16 + 20] = Default_Handler,
    [16 + 21] = FDCAN1_IT0_IRQHandler,
};
