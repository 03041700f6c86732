/* The sections of a Cortex-M image (the board's .ld gives MEMORY). The
 * vector table first, the image's header after it; .data loaded in flash, copied to RAM by the reset
 * handler; .bss zeroed; .noinit first in RAM and left as a reset found it
 * (the word the application leaves its bootloader, at the same address in
 * both images); the stack from the top of RAM down. */
ENTRY(Reset_Handler)
_stack_top = ORIGIN(RAM) + LENGTH(RAM);
SECTIONS
{
    .text : {
        KEEP(*(.vectors))
        KEEP(*(.image_header))  /* right after the vector table: firmware/boot/image_header.h */
        *(.text*)
        *(.rodata*)
        . = ALIGN(4);
    } > FLASH
    .ARM.exidx : { *(.ARM.exidx*) } > FLASH
    .noinit (NOLOAD) : {
        KEEP(*(.noinit))   /* the boot request word first: both images find it at the start of RAM */
        KEEP(*(.noinit.session))  /* then the session word and the starts' count (boot.h), in this order */
        KEEP(*(.noinit.tries))
        KEEP(*(.noinit.*))
        . = ALIGN(4);
    } > RAM
    _data_load = LOADADDR(.data);
    .data : {
        . = ALIGN(4);  /* the reset handler copies words */
        _data_start = .;
        *(.data*)
        . = ALIGN(4);
        _data_end = .;
    } > RAM AT > FLASH
    .bss (NOLOAD) : {
        _bss_start = .;
        *(.bss*)
        *(COMMON)
        . = ALIGN(4);
        _bss_end = .;
    } > RAM
    _heap_start = .;
    /* room for the stack: the build's bound from -fcallgraph-info is at most 7.8 KiB (the Cortex-M0+
     * image's, nested interrupts included; ./tandem build prints each image's) */
    ASSERT(_stack_top - _heap_start >= 8192, "RAM: less than 8 KiB left for the stack")
}
