stride_add_gtest(test_robot LABEL unit
  SOURCES test_robot_description.cpp
  LIBS stride_robot mujoco::mujoco urdfdom::urdfdom_model)
