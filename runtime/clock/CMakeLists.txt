# The runtime clock: sim time in lockstep (advanced by each state's utime), the steady clock with
# absolute-deadline sleeps in real time. Threads are released on it in both modes.
add_library(stride_clock src/clock.cpp)
target_include_directories(stride_clock PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(stride_clock PUBLIC Threads::Threads)
stride_target_warnings(stride_clock)
