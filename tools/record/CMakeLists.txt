# stride_record: LCM traffic to an LCM log file, with an unbounded queue (lcm-logger drops bursts).
add_executable(stride_record main.cpp)
target_link_libraries(stride_record PRIVATE LCM::lcm nlohmann_json::nlohmann_json)
stride_target_warnings(stride_record)
