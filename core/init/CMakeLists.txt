add_library(stride_init src/naive_guess.cpp)
target_include_directories(stride_init PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(stride_init PUBLIC stride_planner)
stride_target_warnings(stride_init)
