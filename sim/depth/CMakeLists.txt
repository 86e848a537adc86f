# Simulated depth sensors (mj_ray), for perception.
add_library(stride_sim_depth src/depth_sensor.cpp)
target_include_directories(stride_sim_depth PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(stride_sim_depth PUBLIC stride_robot_mujoco mujoco::mujoco Eigen3::Eigen)
stride_target_warnings(stride_sim_depth)
