# Timing of the runtime's periodic threads: an allocation-free recorder and order statistics.
add_library(stride_timing src/timing_recorder.cpp)
target_include_directories(stride_timing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
stride_target_warnings(stride_timing)
