stride_add_gtest(test_scenario LABEL unit
  SOURCES test_scenario.cpp
  LIBS stride_scenario)
