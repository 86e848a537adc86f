# stride_robot_mujoco: the robot (and optionally a scene) as a MuJoCo model, from the one URDF.
add_library(stride_robot_mujoco src/mujoco_model.cpp)
target_include_directories(stride_robot_mujoco PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(stride_robot_mujoco PUBLIC stride_robot mujoco::mujoco Eigen3::Eigen
                      PRIVATE urdfdom::urdfdom_model)
stride_target_warnings(stride_robot_mujoco)
