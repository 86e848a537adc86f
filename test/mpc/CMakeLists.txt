stride_add_gtest(test_plan_buffer LABEL unit
  SOURCES test_plan_buffer.cpp
  LIBS stride_mpc_runtime Threads::Threads)

if(TARGET stride_mpc)
  stride_add_gtest(test_receding_horizon LABEL unit
    SOURCES test_receding_horizon.cpp
    LIBS stride_mpc stride_planner_robot)
endif()
