/* the bootloader on the g474: the first 32 KiB of flash (firmware/boot/boot.h),
 * all of RAM while it runs (.noinit first, shared with the application). */
MEMORY
{
    FLASH (rx) : ORIGIN = 0x08000000, LENGTH = 32K
    RAM (rwx)  : ORIGIN = 0x20000000, LENGTH = 128K
}
INCLUDE cortexm.ld
