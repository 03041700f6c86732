/* an386: the image for QEMU's mps2-an386 (an emulated Cortex-M4 with FPU):
 * code in SSRAM1 from 0x00000000 (4 MiB), data in SSRAM2/3 from 0x20000000
 * (4 MiB). Used for the target replay only, never for a board. */
MEMORY
{
    FLASH (rx) : ORIGIN = 0x00000000, LENGTH = 4M
    RAM (rwx)  : ORIGIN = 0x20000000, LENGTH = 4M
}
INCLUDE cortexm.ld
