if(TARGET stride_sim_depth)
  stride_add_gtest(test_depth_sensor LABEL unit
    SOURCES test_depth_sensor.cpp
    LIBS stride_sim_depth)
endif()
