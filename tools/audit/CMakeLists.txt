add_executable(stride_audit main.cpp)
target_link_libraries(stride_audit PRIVATE stride_timing stride_hal stride_lcm_types nlohmann_json::nlohmann_json OpenCV::imgcodecs)
stride_target_warnings(stride_audit)
