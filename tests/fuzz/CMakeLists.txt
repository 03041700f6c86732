# libFuzzer targets (clang only: ./tandem test builds them in build-fuzz/ with
# -DTANDEM_FUZZ=ON, the target fuzz_targets, and runs each on its seed corpus
# for a few seconds as the CTest tests labelled "fuzz"; ./tandem fuzz runs
# them for 10^7 executions each, finding them by that label).

add_custom_target(fuzz_targets)

# fuzz_NAME from SOURCE, linked with LIB and libFuzzer's main, run on the seed corpus corpus/CORPUS
function(tandem_fuzz_target name source lib corpus)
  add_executable(fuzz_${name} ${source})
  target_link_libraries(fuzz_${name} PRIVATE ${lib})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(fuzz_targets fuzz_${name})
  add_test(NAME fuzz_${name} COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzz.sh $<TARGET_FILE:fuzz_${name}>
           ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${corpus})
  set_tests_properties(fuzz_${name} PROPERTIES LABELS fuzz)
endfunction()

foreach(numeric float fixed)
  tandem_fuzz_target(frames_${numeric} fuzz_frames.c tandem_app_${numeric} frames)
endforeach()
tandem_fuzz_target(socketcand fuzz_socketcand.c tandem_host socketcand)
tandem_fuzz_target(lcm_read fuzz_lcm_read.cpp tandem_lcmread lcm_read)
tandem_fuzz_target(scenario fuzz_scenario.cpp tandem_hil_lib scenario)
tandem_hil_kinds(fuzz_scenario)
tandem_fuzz_target(recording fuzz_recording.cpp tandem_calib recording)
