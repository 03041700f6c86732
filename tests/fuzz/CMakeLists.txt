# libFuzzer targets (clang only: ./tandem test builds them in build-fuzz/ with
# -DTANDEM_FUZZ=ON and runs each on its seed corpus for a few seconds;
# ./tandem fuzz runs them for 10^7 executions each).

# fuzz_NAME from SOURCE, linked with LIB and libFuzzer's main
function(tandem_fuzz_target name source lib)
  add_executable(fuzz_${name} ${source})
  target_link_libraries(fuzz_${name} PRIVATE ${lib})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
endfunction()

foreach(numeric float fixed)
  tandem_fuzz_target(frames_${numeric} fuzz_frames.c tandem_app_${numeric})
endforeach()
tandem_fuzz_target(socketcand fuzz_socketcand.c tandem_host)
tandem_fuzz_target(lcm_read fuzz_lcm_read.cpp tandem_lcmread)
tandem_fuzz_target(scenario fuzz_scenario.cpp tandem_hil_lib)
tandem_fuzz_target(recording fuzz_recording.cpp tandem_calib)
