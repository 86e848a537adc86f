stride_add_gtest(test_spline LABEL unit SOURCES test_spline.cpp LIBS stride_spline)
