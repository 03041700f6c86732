# The ODE testbed simulator (C++17) and its LCM telemetry.
find_package(PkgConfig REQUIRED)
pkg_check_modules(ODE REQUIRED IMPORTED_TARGET GLOBAL ode)  # GLOBAL: tests/ builds the testbed alone too
find_package(lcm REQUIRED)
find_package(nlohmann_json REQUIRED)
find_program(LCM_GEN lcm-gen REQUIRED HINTS ${TANDEM_VENV}/bin)

file(GLOB LCM_TYPES ${CMAKE_SOURCE_DIR}/lcmtypes/*.lcm)
set(LCM_CPP_OUT ${TANDEM_GEN}/lcmtypes)
set(LCM_PY_OUT ${TANDEM_GEN}/python)
set(LCM_HPP)
foreach(t ${LCM_TYPES})
  get_filename_component(n ${t} NAME_WE)
  string(REPLACE "tandem_" "" short ${n})
  list(APPEND LCM_HPP ${LCM_CPP_OUT}/tandem/${short}.hpp)
endforeach()
add_custom_command(
  OUTPUT ${LCM_HPP} ${LCM_PY_OUT}/tandem/__init__.py
  COMMAND ${LCM_GEN} --cpp --cpp-hpath ${LCM_CPP_OUT} ${LCM_TYPES}
  COMMAND ${LCM_GEN} --python --ppath ${LCM_PY_OUT} ${LCM_TYPES}
  DEPENDS ${LCM_TYPES}
  COMMENT "Generating LCM types (C++, Python)")
add_custom_target(tandem_lcmtypes DEPENDS ${LCM_HPP})

# everything but the command line and the scenario kinds, as a library (the executable, the scenario
# parser's fuzz target, the kinds' registration test)
add_library(tandem_hil_lib STATIC runner.cpp serve.cpp runner_frames.cpp runner_report.cpp runner_external.cpp plant_run.cpp rig.cpp run_cli.cpp realtime.cpp external.cpp qemu_link.cpp scenario.cpp judge.cpp settle.cpp report.cpp target.cpp
            nodes.cpp telemetry.cpp plant.cpp params.cpp link.cpp link_inproc.cpp replay.cpp replay_export.cpp derive.cpp faults.cpp
            foreign.cpp auth.cpp)
add_dependencies(tandem_hil_lib tandem_lcmtypes tandem_params_gen)
target_include_directories(tandem_hil_lib PUBLIC ${LCM_CPP_OUT} ${TANDEM_GEN} ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tandem_hil_lib PUBLIC PkgConfig::ODE lcm tandem_host tandem_lcmread tandem_paramfile tandem_cli
                      tandem_port_linux tandem_proto tandem_core_double tandem_narm nlohmann_json::nlohmann_json
                      ${CMAKE_DL_LIBS})
target_compile_options(tandem_hil_lib PRIVATE -Wall -Wextra -Werror)
# The scenario kinds: every .cpp of the folders given (hil/scenarios by default) goes into `target`
# itself, so that each kind's TANDEM_KIND registers it at start-up (a static library would drop a file
# nothing names). A new kind is a .cpp and a .scn in hil/scenarios; nothing else names it.
function(tandem_hil_kinds target)
  set(dirs ${ARGN})
  if(NOT dirs)
    set(dirs ${CMAKE_SOURCE_DIR}/hil/scenarios)
  endif()
  foreach(dir ${dirs})
    file(GLOB kinds CONFIGURE_DEPENDS ${dir}/*.cpp)
    target_sources(${target} PRIVATE ${kinds})
  endforeach()
  target_link_libraries(${target} PRIVATE tandem_hil_lib)
endfunction()

add_executable(tandem_hil main.cpp)
tandem_hil_kinds(tandem_hil)
target_compile_options(tandem_hil PRIVATE -Wall -Wextra -Werror)
