# The pure control core, built twice: float and Q31.32 fixed point.
# Its targets see only firmware/core and the generated parameter table: no
# port, HAL or vendor include path, so a stray dependency fails to compile.
include(core/sources.cmake)
list(TRANSFORM TANDEM_CORE_SOURCES PREPEND core/ OUTPUT_VARIABLE CORE_SRC)
set(CORE_WARN -Wall -Wextra -Werror -Wconversion -Wdouble-promotion -Wshadow -Wno-sign-conversion)

# host reference build in double precision (the planar reproduction uses its trajectory)
# (the HIL sizes its scenarios by the configuration and the pre-flight themselves: the whole core)
add_library(tandem_core_double STATIC ${CORE_SRC})
add_dependencies(tandem_core_double tandem_params_gen)
target_include_directories(tandem_core_double PUBLIC core ${TANDEM_GEN})
target_compile_definitions(tandem_core_double PUBLIC CTL_FIXED=0 CTL_DOUBLE=1)
target_compile_options(tandem_core_double PRIVATE ${CORE_WARN})

foreach(numeric float fixed)
  add_library(tandem_core_${numeric} STATIC ${CORE_SRC})
  add_dependencies(tandem_core_${numeric} tandem_params_gen)
  target_include_directories(tandem_core_${numeric} PUBLIC core ${TANDEM_GEN})
  target_compile_options(tandem_core_${numeric} PRIVATE ${CORE_WARN} -ffreestanding)
  if(numeric STREQUAL "fixed")
    target_compile_definitions(tandem_core_${numeric} PUBLIC CTL_FIXED=1)
    # no floating point may be generated in the fixed core: the x86 backend
    # refuses any float/double operation with this flag
    target_compile_options(tandem_core_${numeric} PRIVATE -mgeneral-regs-only)
  else()
    target_compile_definitions(tandem_core_${numeric} PUBLIC CTL_FIXED=0)
  endif()

  # the controller node (portable app) on top of the core
  add_library(tandem_app_${numeric} STATIC app/fw_app.c app/fw_host_cmd.c app/fw_diag.c app/fw_replay.c)
  target_include_directories(tandem_app_${numeric} PUBLIC app hal)
  target_link_libraries(tandem_app_${numeric} PUBLIC tandem_core_${numeric} tandem_proto)
  target_compile_options(tandem_app_${numeric} PRIVATE -Wall -Wextra -Werror)

  # Linux host executable
  add_executable(tandem_fw_${numeric} ports/linux/fw_main.c ports/linux/fw_params_file.c)
  target_compile_definitions(tandem_fw_${numeric} PRIVATE FW_NUMERIC_NAME="${numeric}")
  target_link_libraries(tandem_fw_${numeric} PRIVATE tandem_app_${numeric} tandem_port_linux tandem_host)

  # the node on a recorded input stream (the host side of the target replay)
  add_executable(tandem_fw_replay_${numeric} ports/linux/fw_replay_main.c)
  target_link_libraries(tandem_fw_replay_${numeric} PRIVATE tandem_app_${numeric} tandem_port_linux)

  # in-process module for the HIL (--bus inproc)
  add_library(tandem_fwmod_${numeric} MODULE ports/linux/fw_inproc.c ports/linux/fw_params_file.c)
  set_target_properties(tandem_fwmod_${numeric} PROPERTIES PREFIX "" OUTPUT_NAME tandem_fw_${numeric}
                        C_VISIBILITY_PRESET hidden)
  target_link_libraries(tandem_fwmod_${numeric} PRIVATE tandem_app_${numeric} tandem_port_linux tandem_host
                        -Wl,-Bsymbolic)
endforeach()

# the Linux port's include paths and the transports it runs on (its sources are built per numeric
# build with each executable: the parameter table they fill holds num_t)
add_library(tandem_port_linux INTERFACE)
target_include_directories(tandem_port_linux INTERFACE ports/linux hal app)
target_link_libraries(tandem_port_linux INTERFACE tandem_host)

# the bootloader (UDS over ISO-TP) and its host build on a flash that fails as the STM32G474's does
add_library(tandem_boot_core STATIC boot/boot_uds.c boot/boot_image.c boot/boot_key.c boot/boot_security.c
            proto/tandem_mac.c)
target_include_directories(tandem_boot_core PUBLIC boot hal proto ${TANDEM_GEN})
add_dependencies(tandem_boot_core tandem_proto)
target_compile_options(tandem_boot_core PRIVATE ${CORE_WARN} -ffreestanding)
# the STM32G474's flash, its timings, tears and ECC, and the watchdog, behind boot_flash_t (host only)
add_library(tandem_sim_flash STATIC ports/sim/sim_flash.c)
target_include_directories(tandem_sim_flash PUBLIC ports/sim ports/cortexm)  # g474_silicon.h, g474_layout.h
target_link_libraries(tandem_sim_flash PUBLIC tandem_boot_core)
target_compile_options(tandem_sim_flash PRIVATE ${CORE_WARN})
add_executable(tandem_boot ports/linux/boot_main.c ports/linux/boot_start.c ports/linux/flash_file.c)
target_link_libraries(tandem_boot PRIVATE tandem_sim_flash tandem_host)
target_compile_options(tandem_boot PRIVATE -Wall -Wextra -Werror)
