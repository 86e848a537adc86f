stride_add_gtest(test_runtime_hal LABEL unit SOURCES test_frame_validator.cpp test_lcm_hal.cpp LIBS stride_hal stride_lcm_types)
stride_add_gtest(test_runtime_clock LABEL unit SOURCES test_clock.cpp LIBS stride_onboard_core)
