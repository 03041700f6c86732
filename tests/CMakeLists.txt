# Tier 1, unit (milliseconds): the core in both numeric builds, the protocol, the transports, the
# testbed, the calibration fit. Every unit test carries the CTest label "unit": ./tandem test runs them
# all again under AddressSanitizer and UBSan (build-asan/, the target unit_tests builds them).
find_package(GTest REQUIRED)
add_custom_target(unit_tests)

# a gtest executable NAME from the sources after it, its tests named PREFIX.* and labelled "unit"
function(tandem_unit_test name prefix)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE GTest::gtest_main)
  gtest_discover_tests(${name} TEST_PREFIX "${prefix}." DISCOVERY_TIMEOUT 30 PROPERTIES LABELS unit)
  add_dependencies(unit_tests ${name})
endfunction()

foreach(numeric float fixed)
  tandem_unit_test(test_core_${numeric} ${numeric} unit/test_traj.cpp unit/test_law.cpp unit/test_laws.cpp
                   unit/test_preflight.cpp unit/test_mode.cpp unit/test_params.cpp unit/test_num.cpp)
  target_link_libraries(test_core_${numeric} PRIVATE tandem_core_${numeric} tandem_narm)
endforeach()

foreach(numeric float fixed)
  tandem_unit_test(test_app_${numeric} ${numeric} unit/test_app_rails.cpp unit/test_app_auth.cpp)
  target_link_libraries(test_app_${numeric} PRIVATE tandem_app_${numeric})
endforeach()

tandem_unit_test(test_host host unit/test_host.cpp)
target_link_libraries(test_host PRIVATE tandem_host tandem_port_linux tandem_app_float)

tandem_unit_test(test_lcm_read host unit/test_lcm_read.cpp)
target_link_libraries(test_lcm_read PRIVATE tandem_lcmread)

tandem_unit_test(test_boot boot unit/test_boot.cpp unit/test_boot_key.cpp)
target_link_libraries(test_boot PRIVATE tandem_sim_flash)
# the bootloader on the flash as silicon fails (seconds: 22 800 power cuts), labelled "silicon", not run again
# under the sanitizers
add_executable(test_boot_silicon unit/test_boot_silicon.cpp)
target_link_libraries(test_boot_silicon PRIVATE GTest::gtest_main tandem_sim_flash)
gtest_discover_tests(test_boot_silicon TEST_PREFIX "silicon." DISCOVERY_TIMEOUT 30 PROPERTIES LABELS silicon)

# the ODE testbed alone (its sources; the HIL is one executable)
tandem_unit_test(test_plant plant unit/test_plant.cpp ${CMAKE_SOURCE_DIR}/hil/plant.cpp ${CMAKE_SOURCE_DIR}/hil/params.cpp)
add_dependencies(test_plant tandem_params_gen)
target_include_directories(test_plant PRIVATE ${TANDEM_GEN} ${CMAKE_SOURCE_DIR}/hil)
target_link_libraries(test_plant PRIVATE PkgConfig::ODE tandem_host tandem_paramfile)

tandem_unit_test(test_mac mac unit/test_mac.cpp)
target_link_libraries(test_mac PRIVATE tandem_proto)
# the small build's rounds (no T-table: the Cortex-M0+ image's), against the same vectors
tandem_unit_test(test_mac_small mac_small unit/test_mac.cpp ${CMAKE_SOURCE_DIR}/firmware/proto/tandem_mac.c)
target_include_directories(test_mac_small PRIVATE ${CMAKE_SOURCE_DIR}/firmware/proto)
target_compile_definitions(test_mac_small PRIVATE TANDEM_MAC_SMALL)

tandem_unit_test(test_slcan slcan unit/test_slcan.cpp)
target_link_libraries(test_slcan PRIVATE tandem_proto)

# helper for the Python tests: packs signal values with the generated C code
add_executable(proto_pack unit/proto_pack.c)
target_link_libraries(proto_pack PRIVATE tandem_proto)

# benchmarks (run by ./tandem bench, never as tests)
foreach(numeric float fixed)
  add_executable(bench_step_${numeric} bench/bench_step.c)
  target_link_libraries(bench_step_${numeric} PRIVATE tandem_core_${numeric})
endforeach()

tandem_unit_test(test_narm narm unit/test_narm.cpp unit/test_narm_ch2.cpp)
target_link_libraries(test_narm PRIVATE tandem_narm)
add_executable(bench_narm bench/bench_narm.cpp)
target_link_libraries(bench_narm PRIVATE tandem_narm)
target_compile_options(bench_narm PRIVATE -O2)

tandem_unit_test(test_fit calib unit/test_fit.cpp)
target_link_libraries(test_fit PRIVATE tandem_calib)
# the output-error fit and the validation on a simulated recording: seconds (an integration in 32
# substeps under Ceres' automatic derivatives), so not a unit test: under ASan it ran past 15 minutes
add_executable(test_oe unit/test_oe.cpp)
target_link_libraries(test_oe PRIVATE tandem_calib GTest::gtest_main)
gtest_discover_tests(test_oe TEST_PREFIX "calib." DISCOVERY_TIMEOUT 30 PROPERTIES LABELS calib)

# the HIL with one more scenario kind, from a folder of its own (tests/kinds: a .cpp and a .scn, nothing
# else): what adding a kind takes (tests/py/test_kinds.py runs it). Beside build/firmware, as tandem_hil.
add_executable(tandem_hil_extra_kind ${CMAKE_SOURCE_DIR}/hil/main.cpp)
tandem_hil_kinds(tandem_hil_extra_kind ${CMAKE_SOURCE_DIR}/hil/scenarios ${CMAKE_CURRENT_SOURCE_DIR}/kinds)
set_target_properties(tandem_hil_extra_kind PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
target_compile_options(tandem_hil_extra_kind PRIVATE -Wall -Wextra -Werror)
