/* g474_layout.h - the STM32G474's flash and RAM as Tandem lays them out, one
 * definition for everything that places or reads an image: the bootloader
 * (boot_g474.c, g474_flash.c, and its host model: ports/linux/boot_main.c),
 * both images' linker scripts (g474.ld.in and boot_g474.ld.in, through the C
 * preprocessor) and ./tandem flash (which reads this file). The flash is
 * 512 KiB from 0x08000000 in 2 KiB pages: the bootloader owns the first
 * 32 KiB (its code in all but the last page, which holds the bus key's slot:
 * firmware/boot/boot_key.c), the application the rest but the last page,
 * which holds the bootloader's descriptor of it (firmware/boot/boot.h). RAM
 * is 128 KiB.
 * Plain integers in the linker scripts (TANDEM_LINKER_SCRIPT), unsigned in C. */
#ifndef G474_LAYOUT_H
#define G474_LAYOUT_H

#ifdef TANDEM_LINKER_SCRIPT
#define G474_U(x) x
#else
#define G474_U(x) x##u
#endif

#define BOOT_G474_BASE G474_U(0x08000000)
#define BOOT_G474_SIZE (G474_U(512) * G474_U(1024))
#define BOOT_G474_SECTOR G474_U(2048)
#define BOOT_G474_BOOT_SIZE (G474_U(32) * G474_U(1024))
#define BOOT_G474_APP_START (BOOT_G474_BASE + BOOT_G474_BOOT_SIZE)
/* the bus key's slot: the bootloader region's last page; the bootloader's code before it */
#define BOOT_G474_KEY_ADDR (BOOT_G474_APP_START - BOOT_G474_SECTOR)
#define BOOT_G474_BOOT_CODE_SIZE (BOOT_G474_BOOT_SIZE - BOOT_G474_SECTOR)
/* the application's region: up to the descriptor's page */
#define BOOT_G474_APP_SIZE (BOOT_G474_SIZE - BOOT_G474_BOOT_SIZE - BOOT_G474_SECTOR)
#define BOOT_G474_RAM_BASE G474_U(0x20000000)
#define BOOT_G474_RAM_SIZE (G474_U(128) * G474_U(1024))

#endif
