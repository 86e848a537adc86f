add_library(stride_spline src/phase_spline.cpp)
target_include_directories(stride_spline PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(stride_spline PUBLIC Eigen3::Eigen)
stride_target_warnings(stride_spline)
