/* m0plus: where the image lives. Flash from 0x08000000, RAM from 0x20000000
 * (the STM32 layout; a bootloader, when there is one, moves FLASH up). */
MEMORY
{
    FLASH (rx) : ORIGIN = 0x08000000, LENGTH = 128K
    RAM (rwx)  : ORIGIN = 0x20000000, LENGTH = 36K
}
INCLUDE cortexm.ld
