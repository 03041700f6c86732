# Tier 1, unit (milliseconds): the core in both numeric builds, the protocol, the transports.
find_package(GTest REQUIRED)

foreach(numeric float fixed)
  add_executable(test_core_${numeric} unit/test_traj.cpp unit/test_law.cpp unit/test_laws.cpp unit/test_preflight.cpp unit/test_params.cpp
                 unit/test_num.cpp)
  target_link_libraries(test_core_${numeric} PRIVATE tandem_core_${numeric} tandem_narm GTest::gtest_main)
  gtest_discover_tests(test_core_${numeric} TEST_PREFIX "${numeric}." DISCOVERY_TIMEOUT 30)
endforeach()

foreach(numeric float fixed)
  add_executable(test_app_${numeric} unit/test_app_rails.cpp)
  target_link_libraries(test_app_${numeric} PRIVATE tandem_app_${numeric} GTest::gtest_main)
  gtest_discover_tests(test_app_${numeric} TEST_PREFIX "${numeric}." DISCOVERY_TIMEOUT 30)
endforeach()

add_executable(test_host unit/test_host.cpp)
target_link_libraries(test_host PRIVATE tandem_host tandem_port_linux tandem_app_float GTest::gtest_main)
gtest_discover_tests(test_host TEST_PREFIX "host." DISCOVERY_TIMEOUT 30)

add_executable(test_lcm_read unit/test_lcm_read.cpp)
target_link_libraries(test_lcm_read PRIVATE tandem_lcmread GTest::gtest_main)
gtest_discover_tests(test_lcm_read TEST_PREFIX "host." DISCOVERY_TIMEOUT 30)

add_executable(test_boot unit/test_boot.cpp)
target_link_libraries(test_boot PRIVATE tandem_boot_core GTest::gtest_main)
gtest_discover_tests(test_boot TEST_PREFIX "boot." DISCOVERY_TIMEOUT 30)

# the ODE testbed alone (its sources; the HIL is one executable)
add_executable(test_plant unit/test_plant.cpp ${CMAKE_SOURCE_DIR}/hil/plant.cpp ${CMAKE_SOURCE_DIR}/hil/params.cpp)
add_dependencies(test_plant tandem_params_gen)
target_include_directories(test_plant PRIVATE ${TANDEM_GEN} ${CMAKE_SOURCE_DIR}/hil)
target_link_libraries(test_plant PRIVATE PkgConfig::ODE tandem_host tandem_paramfile GTest::gtest_main)
gtest_discover_tests(test_plant TEST_PREFIX "plant." DISCOVERY_TIMEOUT 30)

# helper for the Python tests: packs signal values with the generated C code
add_executable(proto_pack unit/proto_pack.c)
target_link_libraries(proto_pack PRIVATE tandem_proto)

# benchmarks (run by ./tandem bench, never as tests)
foreach(numeric float fixed)
  add_executable(bench_step_${numeric} bench/bench_step.c)
  target_link_libraries(bench_step_${numeric} PRIVATE tandem_core_${numeric})
endforeach()

add_executable(test_narm unit/test_narm.cpp unit/test_narm_ch2.cpp)
target_link_libraries(test_narm PRIVATE tandem_narm GTest::gtest_main)
gtest_discover_tests(test_narm TEST_PREFIX "narm." DISCOVERY_TIMEOUT 30)
add_executable(bench_narm bench/bench_narm.cpp)
target_link_libraries(bench_narm PRIVATE tandem_narm)
target_compile_options(bench_narm PRIVATE -O2)

add_executable(test_fit unit/test_fit.cpp)
target_link_libraries(test_fit PRIVATE tandem_calib GTest::gtest_main)
gtest_discover_tests(test_fit TEST_PREFIX "calib." DISCOVERY_TIMEOUT 30)
