stride_add_gtest(test_elevation LABEL unit
  SOURCES test_elevation.cpp
  LIBS stride_elevation)
