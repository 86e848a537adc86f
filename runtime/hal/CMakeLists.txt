# The robot-side contract: one HAL interface (fixed-size sensor and command frames), its LCM
# implementation, and the frame checks (sequence, staleness, finiteness) with counters.
add_library(stride_hal src/frames.cpp src/lcm_hal.cpp)
target_include_directories(stride_hal PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(stride_hal PUBLIC stride_clock stride_lcm_types LCM::lcm)
stride_target_warnings(stride_hal)
