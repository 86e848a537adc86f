if(TARGET stride_sim_depth AND TARGET stride_perception)
  stride_add_gtest(test_perception LABEL unit
    SOURCES test_perception_pipeline.cpp
    LIBS stride_perception stride_sim_depth)
endif()
if(TARGET stride_perception_runtime)
  stride_add_gtest(test_perception_runtime LABEL unit
    SOURCES test_perception_runtime.cpp
    LIBS stride_perception_runtime LCM::lcm)
endif()
