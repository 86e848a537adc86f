add_library(stride_terrain src/terrain.cpp)
target_include_directories(stride_terrain PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(stride_terrain PUBLIC Eigen3::Eigen)
stride_target_warnings(stride_terrain)
