# The general theory of thesis chapters 2-3 (C++17, Eigen): the n-arm library,
# the chapter-2 analysis CLI and the planar two-arm simulation of 3.7.
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(nlohmann_json REQUIRED)

add_library(tandem_narm STATIC narm.cpp planar.cpp response.cpp)
target_include_directories(tandem_narm PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tandem_narm PUBLIC Eigen3::Eigen)
target_compile_options(tandem_narm PRIVATE -Wall -Wextra -Werror)

add_executable(tandem_kin kin_main.cpp)
target_link_libraries(tandem_kin PRIVATE tandem_narm tandem_cli nlohmann_json::nlohmann_json)

# the thesis's planar two-arm simulation (3.7); its targets come from the
# control core's trajectory (eq. 3-42), built in double precision
add_executable(tandem_planar planar_main.cpp planar_sim.cpp)
target_link_libraries(tandem_planar PRIVATE tandem_narm tandem_core_double tandem_cli nlohmann_json::nlohmann_json)
target_compile_options(tandem_planar PRIVATE -Wall -Wextra -Werror)
