# The controller for a microcontroller: the same core and node as the host
# builds, linked into a Cortex-M image. Configured by ./tandem build --target
# BOARD with the toolchain file beside this one and the host build's generated
# sources (TANDEM_GEN: the parameter table, the DBC's pack/unpack).
#   g474    STM32G474-class, Cortex-M4F (512 KiB flash, 128 KiB RAM)
#   m0plus  a Cortex-M0+ without an FPU (128 KiB flash, 36 KiB RAM): the
#           fixed-point core's no-floating-point proof
#   an386   QEMU's mps2-an386 (Cortex-M4F): the node on a recorded input
#           stream (the target replay, ./tandem target-replay), not a board
# g474 also builds the bootloader (tandem_boot_g474: firmware/boot on the
# board's FDCAN and flash drivers, ports/cortexm/g474_*.c).
cmake_minimum_required(VERSION 3.20)
project(tandem_target C)
set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)

set(TANDEM_BOARD g474 CACHE STRING "g474, m0plus or an386")
set(TANDEM_NUMERIC float CACHE STRING "float or fixed")
if(NOT TANDEM_GEN)
  message(FATAL_ERROR "TANDEM_GEN: the host build's generated sources (build/gen)")
endif()
get_filename_component(FW ${CMAKE_CURRENT_SOURCE_DIR}/.. ABSOLUTE)

set(PORT_SRC ${FW}/ports/cortexm/main.c ${FW}/ports/cortexm/generic_board.c)
if(TANDEM_BOARD STREQUAL "g474" OR TANDEM_BOARD STREQUAL "an386")
  set(CPU -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard)
  if(TANDEM_BOARD STREQUAL "an386")
    set(PORT_SRC ${FW}/ports/cortexm/replay_an386.c ${FW}/app/fw_replay.c)
  else()
    set(PORT_SRC ${FW}/ports/cortexm/main.c ${FW}/ports/cortexm/g474_board.c ${FW}/boot/boot_key.c
                 ${FW}/boot/boot_image.c)
  endif()
elseif(TANDEM_BOARD STREQUAL "m0plus")
  set(CPU -mcpu=cortex-m0plus -mthumb -mfloat-abi=soft)
  if(NOT TANDEM_NUMERIC STREQUAL "fixed")
    message(FATAL_ERROR "m0plus has no FPU: it takes the fixed-point core only (--numeric fixed)")
  endif()
  set(BOARD_DEFS TANDEM_MAC_SMALL)  # its 128 KiB have no room for the MAC's 1 KiB table
else()
  message(FATAL_ERROR "unknown board '${TANDEM_BOARD}' (g474, m0plus, an386)")
endif()
if(TANDEM_NUMERIC STREQUAL "fixed")
  set(NUMERIC_DEF CTL_FIXED=1)
elseif(TANDEM_NUMERIC STREQUAL "float")
  set(NUMERIC_DEF CTL_FIXED=0)
else()
  message(FATAL_ERROR "TANDEM_NUMERIC is float or fixed, not '${TANDEM_NUMERIC}'")
endif()

# a board's linker script: NAME.ld as it is, or NAME.ld.in through the C preprocessor (its layout header,
# g474_layout.h, is the one definition of where the images live) into this build as NAME.ld
function(tandem_linker_script target name)
  set(src ${FW}/ports/cortexm/${name}.ld)
  if(EXISTS ${src}.in)
    set(src ${CMAKE_BINARY_DIR}/${name}.ld)
    add_custom_command(OUTPUT ${src}
      COMMAND ${CMAKE_C_COMPILER} -E -P -x c -undef -DTANDEM_LINKER_SCRIPT -I${FW}/ports/cortexm
              ${FW}/ports/cortexm/${name}.ld.in -o ${src}
      DEPENDS ${FW}/ports/cortexm/${name}.ld.in ${FW}/ports/cortexm/g474_layout.h
      COMMENT "Linker script ${name}.ld from its layout")
    add_custom_target(${target}_ld DEPENDS ${src})
    add_dependencies(${target} ${target}_ld)
  endif()
  set_target_properties(${target} PROPERTIES LINK_DEPENDS ${src})
  target_link_options(${target} PRIVATE -L${FW}/ports/cortexm -T${src})
endfunction()

include(${FW}/core/sources.cmake)
list(TRANSFORM TANDEM_CORE_SOURCES PREPEND ${FW}/core/ OUTPUT_VARIABLE CORE_SRC)
string(TOUPPER ${TANDEM_BOARD} BOARD_UPPER)
# an image: the core, the node and the port's sources, with the board's options
function(tandem_image name)
  add_executable(${name}
    ${CORE_SRC}
    ${FW}/app/fw_app.c ${FW}/app/fw_host_cmd.c ${FW}/app/fw_diag.c ${TANDEM_GEN}/tandem_proto.c
    ${FW}/proto/tandem_mac.c
    ${FW}/ports/cortexm/startup.c ${ARGN})
  set_target_properties(${name} PROPERTIES SUFFIX ".elf")
  target_include_directories(${name} PRIVATE ${FW}/core ${FW}/app ${FW}/hal ${FW}/boot ${FW}/proto ${TANDEM_GEN})
  target_compile_definitions(${name} PRIVATE ${NUMERIC_DEF} ${BOARD_DEFS}
                             TANDEM_IMAGE_BOARD=TANDEM_BOARD_${BOARD_UPPER})
  if(TANDEM_BOARD STREQUAL "m0plus")
    # its 128 KiB are nearly full: the node's frame handling and the MAC for size, the core for speed
    set_source_files_properties(${FW}/app/fw_app.c ${FW}/app/fw_host_cmd.c ${FW}/app/fw_diag.c
                                ${FW}/proto/tandem_mac.c PROPERTIES COMPILE_OPTIONS -Os)
  endif()
  target_compile_options(${name} PRIVATE ${CPU} -O2 -g -ffreestanding -ffunction-sections
                         -fdata-sections -fstack-usage -fcallgraph-info=su -Wall -Wextra -Werror -Wdouble-promotion)
  target_link_options(${name} PRIVATE ${CPU} -nostartfiles --specs=nano.specs --specs=nosys.specs
                      -Wl,--gc-sections -Wl,-Map=${name}.map)
  tandem_linker_script(${name} ${TANDEM_BOARD})
  add_custom_command(TARGET ${name} POST_BUILD
    COMMAND arm-none-eabi-objcopy -O binary ${name}.elf ${name}.bin
    COMMAND arm-none-eabi-objcopy -O ihex ${name}.elf ${name}.hex
    COMMENT "bin and hex of ${name}")
endfunction()

tandem_image(tandem_fw_${TANDEM_BOARD} ${PORT_SRC})
# an386 also builds the controller's image for the processor-in-the-loop runs (tandem_hil run --controller
# qemu): main.c, the same node port a board runs, on an386_board.c (its bus an SLCAN link on UART0, IRQ 0,
# and on the LAN9118 Ethernet, IRQ 13)
if(TANDEM_BOARD STREQUAL "an386")
  tandem_image(tandem_pil_an386 ${FW}/ports/cortexm/main.c ${FW}/ports/cortexm/an386_board.c
               ${FW}/ports/cortexm/lan9118.c ${FW}/proto/slcan.c)
  target_compile_definitions(tandem_pil_an386 PRIVATE TANDEM_CAN_IRQ=0 TANDEM_CAN_IRQ2=13)
endif()



# the bootloader (firmware/boot) for the g474, in the first 32 KiB: its own image, flashed once with a debugger
if(TANDEM_BOARD STREQUAL "g474")
  add_executable(tandem_boot_g474 ${FW}/boot/boot_uds.c ${FW}/boot/boot_image.c ${FW}/boot/boot_key.c ${FW}/boot/boot_security.c
    ${FW}/proto/tandem_mac.c ${FW}/ports/cortexm/boot_g474.c
    ${FW}/ports/cortexm/g474_board.c ${FW}/ports/cortexm/g474_flash.c ${FW}/ports/cortexm/startup.c)
  set_target_properties(tandem_boot_g474 PROPERTIES SUFFIX ".elf")
  target_include_directories(tandem_boot_g474 PRIVATE ${FW}/boot ${FW}/hal ${FW}/proto ${FW}/ports/cortexm ${TANDEM_GEN})
  target_compile_definitions(tandem_boot_g474 PRIVATE TANDEM_IMAGE_BOARD=TANDEM_BOARD_G474)
  target_compile_options(tandem_boot_g474 PRIVATE ${CPU} -Os -g -ffreestanding -ffunction-sections -fdata-sections
                         -fstack-usage -fcallgraph-info=su -Wall -Wextra -Werror -Wdouble-promotion)
  target_link_options(tandem_boot_g474 PRIVATE ${CPU} -nostartfiles --specs=nano.specs --specs=nosys.specs
                      -Wl,--gc-sections -Wl,-Map=tandem_boot_g474.map)
  tandem_linker_script(tandem_boot_g474 boot_g474)
  add_custom_command(TARGET tandem_boot_g474 POST_BUILD
    COMMAND arm-none-eabi-objcopy -O binary tandem_boot_g474.elf tandem_boot_g474.bin
    COMMAND arm-none-eabi-objcopy -O ihex tandem_boot_g474.elf tandem_boot_g474.hex
    COMMENT "bin and hex of the bootloader")
endif()
