/* g474: where the application lives. The STM32's flash is 512 KiB from
 * 0x08000000 in 2 KiB pages: the bootloader owns the first 32 KiB, the
 * application the rest but the last page, which holds the bootloader's
 * descriptor of it (firmware/boot/boot.h). RAM is 128 KiB from 0x20000000. */
MEMORY
{
    FLASH (rx) : ORIGIN = 0x08008000, LENGTH = 478K
    RAM (rwx)  : ORIGIN = 0x20000000, LENGTH = 128K
}
INCLUDE cortexm.ld
