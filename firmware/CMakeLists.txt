# The pure control core, built twice: float and Q31.32 fixed point.
# Its targets see only firmware/core and the generated parameter table: no
# port, HAL or vendor include path, so a stray dependency fails to compile.
set(CORE_SRC
  core/ctl_traj.c core/ctl_params.c core/ctl_observer.c core/ctl_coop.c core/ctl_ctrl.c)
set(CORE_WARN -Wall -Wextra -Werror -Wconversion -Wdouble-promotion -Wshadow -Wno-sign-conversion)

# host reference build in double precision (the planar reproduction uses its trajectory)
add_library(tandem_core_double STATIC core/ctl_traj.c)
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
  add_library(tandem_app_${numeric} STATIC app/fw_app.c)
  target_include_directories(tandem_app_${numeric} PUBLIC app hal)
  target_link_libraries(tandem_app_${numeric} PUBLIC tandem_core_${numeric} tandem_proto)
  target_compile_options(tandem_app_${numeric} PRIVATE -Wall -Wextra -Werror)

  # Linux host executable
  add_executable(tandem_fw_${numeric} ports/linux/fw_main.c ports/linux/fw_params_file.c)
  target_compile_definitions(tandem_fw_${numeric} PRIVATE FW_NUMERIC_NAME="${numeric}")
  target_link_libraries(tandem_fw_${numeric} PRIVATE tandem_app_${numeric} tandem_host)

  # in-process module for the HIL (--bus inproc)
  add_library(tandem_fwmod_${numeric} MODULE ports/linux/fw_inproc.c ports/linux/fw_params_file.c)
  set_target_properties(tandem_fwmod_${numeric} PROPERTIES PREFIX "" OUTPUT_NAME tandem_fw_${numeric}
                        C_VISIBILITY_PRESET hidden)
  target_link_libraries(tandem_fwmod_${numeric} PRIVATE tandem_app_${numeric} tandem_host -Wl,-Bsymbolic)
endforeach()

# host-side transports and helpers (Linux)
add_library(tandem_host STATIC
  ports/linux/tandem_bus.c ports/linux/socketcand_text.c ports/linux/tandem_hub.c ports/linux/decimal.c
  ports/linux/time_linux.c)
target_include_directories(tandem_host PUBLIC ports/linux hal app)
target_compile_options(tandem_host PRIVATE -Wall -Wextra -Werror)
find_package(Threads REQUIRED)
target_link_libraries(tandem_host PUBLIC Threads::Threads)

add_executable(tandem_hub ports/linux/hub_main.c)
target_link_libraries(tandem_hub PRIVATE tandem_host)

# the n-arm library of chapters 2-3 (C++17, Eigen)
find_package(Eigen3 REQUIRED NO_MODULE)
add_library(tandem_narm STATIC narm/narm.cpp narm/planar.cpp)
target_include_directories(tandem_narm PUBLIC narm)
target_link_libraries(tandem_narm PUBLIC Eigen3::Eigen)
target_compile_options(tandem_narm PRIVATE -Wall -Wextra -Werror)

find_package(nlohmann_json REQUIRED)
add_executable(tandem_kin narm/kin_main.cpp)
target_link_libraries(tandem_kin PRIVATE tandem_narm nlohmann_json::nlohmann_json)
