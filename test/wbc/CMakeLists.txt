stride_add_gtest(test_wbc_model LABEL unit SOURCES test_controller_model.cpp LIBS stride_wbc mujoco::mujoco)
stride_add_gtest(test_wbc_qp LABEL unit SOURCES test_whole_body_controller.cpp LIBS stride_wbc)
stride_add_gtest(test_wbc_contact LABEL unit SOURCES test_contact_logic.cpp test_stand_reference.cpp LIBS stride_wbc)
# Its own binary: it replaces the global operator new to count allocations during ticks.
stride_add_gtest(test_wbc_no_alloc LABEL unit SOURCES test_no_allocation.cpp LIBS stride_wbc)
# Closed loop with the simulator's physics in process (no LCM): swing and contact regain.
stride_add_gtest(test_wbc_closed_loop LABEL unit SOURCES test_closed_loop.cpp LIBS stride_wbc stride_sim_core stride_scenario)
stride_add_gtest(test_wbc_actuation_delay LABEL unit SOURCES test_actuation_delay.cpp LIBS stride_wbc)
