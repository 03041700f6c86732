/* startup.c - Cortex-M reset and vector table: enable the FPU where there is
 * one, copy .data from flash, zero .bss, unmask interrupts, call main. A port
 * gives the core's faults, the NMI, SysTick and its CAN interrupt their
 * handlers (g474_board.c: a fault resets); whatever it does not define traps. */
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
void NMI_Handler(void) __attribute__((weak, alias("Default_Handler")));
void HardFault_Handler(void) __attribute__((weak, alias("Default_Handler")));
void MemManage_Handler(void) __attribute__((weak, alias("Default_Handler")));
void BusFault_Handler(void) __attribute__((weak, alias("Default_Handler")));
void UsageFault_Handler(void) __attribute__((weak, alias("Default_Handler")));
void SysTick_Handler(void) __attribute__((weak, alias("Default_Handler")));
void FDCAN1_IT0_IRQHandler(void) __attribute__((weak, alias("Default_Handler")));

#define VECTORS (16 + 102) /* the core's, then all of the G474's 102 (FDCAN1_IT0 is 21): no code word as a handler */
/* the interrupt the board's bus raises (its handler keeps the G474's name): FDCAN1_IT0 on the G474, UART0's
 * receive on QEMU's mps2-an386 (an386_board.c), and TANDEM_CAN_IRQ2 a second one (the mps2's Ethernet) */
#ifndef TANDEM_CAN_IRQ
#define TANDEM_CAN_IRQ 21
#endif
__attribute__((section(".vectors"), used)) static void (*const vectors[VECTORS])(void);

void Reset_Handler(void)
{
#if defined(__ARM_ARCH_7EM__)
    /* VTOR: this image's vector table, wherever it was linked (behind the bootloader on the g474) */
    *(volatile uint32_t *)0xE000ED08u = (uint32_t)(uintptr_t)vectors;
#endif
#if defined(__ARM_FP)
    /* CPACR: full access to CP10 and CP11 (the FPU) before any float instruction */
    *(volatile uint32_t *)0xE000ED88u |= (0xFu << 20);
    __asm volatile("dsb\n\tisb");
#endif
    const uint32_t *src = &_data_load;
    for (uint32_t *dst = &_data_start; dst < &_data_end;) {
        *dst++ = *src++;
    }
    for (uint32_t *dst = &_bss_start; dst < &_bss_end;) {
        *dst++ = 0;
    }
    __asm volatile("cpsie i"); /* the bootloader masks them before it jumps here */
    (void)main();
    for (;;) {
    }
}

/* what the image says of itself (image_header.h): right after the vector table, which points at it */
__attribute__((section(".image_header"), used)) static const tandem_image_header_t header = {
    TANDEM_IMAGE_MAGIC, TANDEM_IMAGE_BOARD, (uint32_t)(uintptr_t)vectors, TANDEM_IMAGE_VERSION};

/* the core's exceptions (0-15), then the device's interrupts: those a driver
 * uses have handlers, the others trap (the range first, then the bus's over it); entry 7 (reserved by the
 * core) points at the image's header */
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Woverride-init"
__attribute__((section(".vectors"), used)) static void (*const vectors[VECTORS])(void) = {
    (void (*)(void))(uintptr_t)&_stack_top,
    Reset_Handler,
    NMI_Handler,
    HardFault_Handler,
    MemManage_Handler,
    BusFault_Handler,
    UsageFault_Handler,
    (void (*)(void))(uintptr_t)&header, 0, 0, 0,
    Default_Handler, /* SVCall */
    Default_Handler, /* DebugMon */
    0,
    Default_Handler, /* PendSV */
    SysTick_Handler,
    [16 ... 16 + 101] = Default_Handler,
    [16 + TANDEM_CAN_IRQ] = FDCAN1_IT0_IRQHandler,
#ifdef TANDEM_CAN_IRQ2
    [16 + TANDEM_CAN_IRQ2] = FDCAN1_IT0_IRQHandler,
#endif
};
#pragma GCC diagnostic pop
