stride_add_gtest(test_terrain LABEL unit SOURCES test_terrain.cpp LIBS stride_terrain)
