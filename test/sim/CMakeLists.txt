stride_add_gtest(test_mujoco_model LABEL unit
  SOURCES test_mujoco_model.cpp
  LIBS stride_robot_mujoco mujoco::mujoco)
