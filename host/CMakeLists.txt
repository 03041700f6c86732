# Host infrastructure the firmware does not need: the CAN transports behind one
# handle (SocketCAN, the socketcand hub, in-process), the hub itself, the
# socketcand text codec and exact decimal parsing.
add_library(tandem_host STATIC tandem_bus.c socketcand_text.c tandem_hub.c decimal.c)
target_include_directories(tandem_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/firmware/hal)
target_compile_options(tandem_host PRIVATE -Wall -Wextra -Werror)
find_package(Threads REQUIRED)
target_link_libraries(tandem_host PUBLIC Threads::Threads)

add_executable(tandem_hub hub_main.c)
target_link_libraries(tandem_hub PRIVATE tandem_host)

# command-line parsing shared by the host programs (C++)
add_library(tandem_cli STATIC cli.cpp)
target_include_directories(tandem_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(tandem_cli PRIVATE -Wall -Wextra -Werror)
