# Stiffness calibration on Ceres: tandem_calibrate fits the model.* parameters
# from a recording of the bus.
find_package(Ceres REQUIRED)
find_package(lcm REQUIRED)
find_package(nlohmann_json REQUIRED)
add_library(tandem_calib STATIC frames.cpp series.cpp fit.cpp judge.cpp oe.cpp oe_fit.cpp validate.cpp)
add_dependencies(tandem_calib tandem_lcmtypes tandem_params_gen)
target_include_directories(tandem_calib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} PRIVATE ${TANDEM_GEN}/lcmtypes ${TANDEM_GEN})
target_link_libraries(tandem_calib PUBLIC Ceres::ceres lcm tandem_proto tandem_host tandem_lcmread)
target_compile_options(tandem_calib PRIVATE -Wall -Wextra -Werror)

add_executable(tandem_calibrate main.cpp report.cpp)
target_include_directories(tandem_calibrate PRIVATE ${TANDEM_GEN})
target_link_libraries(tandem_calibrate PRIVATE tandem_calib tandem_paramfile tandem_cli nlohmann_json::nlohmann_json)
target_compile_options(tandem_calibrate PRIVATE -Wall -Wextra -Werror)
