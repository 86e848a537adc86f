stride_add_gtest(test_plan_buffer LABEL unit
  SOURCES test_plan_buffer.cpp
  LIBS stride_mpc_runtime Threads::Threads)
