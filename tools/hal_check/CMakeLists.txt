# stride_hal_check: conformance of a robot-side HAL peer (stride_sim or a robot driver) over LCM.
add_executable(stride_hal_check main.cpp)
target_link_libraries(stride_hal_check PRIVATE stride_robot stride_hal stride_lcm_types LCM::lcm nlohmann_json::nlohmann_json)
stride_target_warnings(stride_hal_check)
