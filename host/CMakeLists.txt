# Host infrastructure the firmware does not need: the CAN transports behind one
# handle (SocketCAN, the socketcand hub, in-process), the hub itself, the
# socketcand text codec and exact decimal parsing.
add_library(tandem_host STATIC tandem_bus.c socketcand_text.c tandem_hub.c decimal.c tandem_key.c)
target_include_directories(tandem_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/firmware/hal)
target_compile_options(tandem_host PRIVATE -Wall -Wextra -Werror)
find_package(Threads REQUIRED)
target_link_libraries(tandem_host PUBLIC Threads::Threads)

add_executable(tandem_hub hub_main.c)
target_link_libraries(tandem_hub PRIVATE tandem_host)

# parameter files and the schema they name (C++; the schema is generated)
add_library(tandem_paramfile STATIC param_file.cpp)
add_dependencies(tandem_paramfile tandem_params_gen)
target_include_directories(tandem_paramfile PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${TANDEM_GEN})
target_compile_options(tandem_paramfile PRIVATE -Wall -Wextra -Werror)

# command-line parsing shared by the host programs (C++)
add_library(tandem_cli STATIC cli.cpp)
target_include_directories(tandem_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(tandem_cli PRIVATE -Wall -Wextra -Werror)

# LCM logs read without trusting their lengths (C++)
add_library(tandem_lcmread STATIC lcm_read.cpp)
target_include_directories(tandem_lcmread PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(tandem_lcmread PRIVATE -Wall -Wextra -Werror)

# what an LCM log holds, from its headers alone (./tandem log info)
find_package(nlohmann_json REQUIRED)
add_executable(tandem_lcm_scan lcm_scan_main.cpp)
target_link_libraries(tandem_lcm_scan PRIVATE tandem_lcmread nlohmann_json::nlohmann_json)
target_compile_options(tandem_lcm_scan PRIVATE -Wall -Wextra -Werror)
