add_library(stride_robot src/robot_description.cpp)
target_include_directories(stride_robot PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(stride_robot PUBLIC Eigen3::Eigen PRIVATE urdfdom::urdfdom_model)
target_compile_definitions(stride_robot PRIVATE
  STRIDE_DEFAULT_URDF="${CMAKE_CURRENT_SOURCE_DIR}/urdf/anymal_c.urdf")
stride_target_warnings(stride_robot)
add_subdirectory(mujoco)
