cmake_minimum_required(VERSION 3.20)
project(tandem VERSION 0.1 LANGUAGES C CXX)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(TANDEM_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
if(TANDEM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

option(TANDEM_FUZZ "Build the libFuzzer targets (tests/fuzz; clang)" OFF)
if(TANDEM_FUZZ)
  if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "TANDEM_FUZZ needs clang (CC=clang CXX=clang++)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# Python of the project venv (./tandem passes it); generators and pytest run with it.
if(NOT TANDEM_PYTHON)
  find_program(TANDEM_PYTHON python3 REQUIRED)
endif()

set(TANDEM_GEN ${CMAKE_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${TANDEM_GEN})

# --- parameter schema -> C tables ------------------------------------------
# (TANDEM_PARAMS_CSV: another schema, for a build whose parameter table differs: tests/py/test_external.py)
set(TANDEM_PARAMS_CSV ${CMAKE_SOURCE_DIR}/firmware/params/params.csv CACHE FILEPATH "the parameter schema")
set(PARAMS_CSV ${TANDEM_PARAMS_CSV})
add_custom_command(
  OUTPUT ${TANDEM_GEN}/ctl_params_gen.h ${TANDEM_GEN}/tandem_params_all.h
  COMMAND ${TANDEM_PYTHON} ${CMAKE_SOURCE_DIR}/firmware/params/gen_params.py ${PARAMS_CSV} ${TANDEM_GEN}
  DEPENDS ${PARAMS_CSV} ${CMAKE_SOURCE_DIR}/firmware/params/gen_params.py
  COMMENT "Generating parameter tables from params.csv")
# ... and the figures schema -> the judges' names for them
set(FIGURES_CSV ${CMAKE_SOURCE_DIR}/firmware/params/figures.csv)
add_custom_command(
  OUTPUT ${TANDEM_GEN}/tandem_figures_gen.h
  COMMAND ${TANDEM_PYTHON} ${CMAKE_SOURCE_DIR}/firmware/params/gen_figures.py ${FIGURES_CSV} ${TANDEM_GEN}
  DEPENDS ${FIGURES_CSV} ${CMAKE_SOURCE_DIR}/firmware/params/gen_figures.py
  COMMENT "Generating the figures' names from figures.csv")
add_custom_target(tandem_params_gen DEPENDS ${TANDEM_GEN}/ctl_params_gen.h ${TANDEM_GEN}/tandem_params_all.h
                  ${TANDEM_GEN}/tandem_figures_gen.h)

# --- DBC -> C pack/unpack (cantools, integer only) --------------------------
set(DBC ${CMAKE_SOURCE_DIR}/firmware/proto/tandem.dbc)
add_custom_command(
  OUTPUT ${TANDEM_GEN}/tandem_proto.c ${TANDEM_GEN}/tandem_proto.h
  COMMAND ${TANDEM_PYTHON} -m cantools generate_c_source --no-floating-point-numbers
          --database-name tandem_proto -o ${TANDEM_GEN} ${DBC}
  DEPENDS ${DBC}
  COMMENT "Generating CAN pack/unpack from tandem.dbc")
# ... and the scalings and value names cantools' C leaves out (one copy: the DBC)
add_custom_command(
  OUTPUT ${TANDEM_GEN}/tandem_proto_meta.h
  COMMAND ${TANDEM_PYTHON} ${CMAKE_SOURCE_DIR}/firmware/proto/gen_proto_meta.py ${DBC} ${TANDEM_GEN}
  DEPENDS ${DBC} ${CMAKE_SOURCE_DIR}/firmware/proto/gen_proto_meta.py
  COMMENT "Generating CAN scalings and value names from tandem.dbc")
# with the MAC of the authenticated host traffic (tandem_mac.h)
add_library(tandem_proto STATIC ${TANDEM_GEN}/tandem_proto.c ${TANDEM_GEN}/tandem_proto_meta.h
            firmware/proto/tandem_mac.c firmware/proto/slcan.c)
target_include_directories(tandem_proto PUBLIC ${TANDEM_GEN} ${CMAKE_SOURCE_DIR}/firmware/proto
                           ${CMAKE_SOURCE_DIR}/firmware/hal)

add_subdirectory(host)
add_subdirectory(firmware)
add_subdirectory(theory)
add_subdirectory(hil)
add_subdirectory(calibration)

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
if(TANDEM_FUZZ)
  enable_testing()  # the fuzz targets are CTest tests labelled "fuzz" (BUILD_TESTING is off there)
  add_subdirectory(tests/fuzz)
endif()
