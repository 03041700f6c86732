# libFuzzer targets (clang only: ./tandem test builds them in build-fuzz/ with
# -DTANDEM_FUZZ=ON and runs each on its seed corpus for a few seconds;
# tools/fuzz_long.py runs them for 10^7 executions each).
foreach(numeric float fixed)
  add_executable(fuzz_frames_${numeric} fuzz_frames.c)
  target_link_libraries(fuzz_frames_${numeric} PRIVATE tandem_app_${numeric})
  target_link_options(fuzz_frames_${numeric} PRIVATE -fsanitize=fuzzer)
endforeach()

add_executable(fuzz_socketcand fuzz_socketcand.c)
target_link_libraries(fuzz_socketcand PRIVATE tandem_host)
target_link_options(fuzz_socketcand PRIVATE -fsanitize=fuzzer)

add_executable(fuzz_lcm_read fuzz_lcm_read.cpp)
target_link_libraries(fuzz_lcm_read PRIVATE tandem_lcmread)
target_link_options(fuzz_lcm_read PRIVATE -fsanitize=fuzzer)

add_executable(fuzz_scenario fuzz_scenario.cpp)
target_link_libraries(fuzz_scenario PRIVATE tandem_hil_lib)
target_link_options(fuzz_scenario PRIVATE -fsanitize=fuzzer)

add_executable(fuzz_recording fuzz_recording.cpp)
target_link_libraries(fuzz_recording PRIVATE tandem_calib)
target_link_options(fuzz_recording PRIVATE -fsanitize=fuzzer)
