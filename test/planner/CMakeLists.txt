set(_planner_test_libs stride_planner stride_planner_robot stride_init stride_task_file)
stride_add_gtest(test_planner_jacobians LABEL unit SOURCES test_jacobians.cpp LIBS ${_planner_test_libs} TIMEOUT 300)
stride_add_gtest(test_planner_solve LABEL unit SOURCES test_solve.cpp LIBS ${_planner_test_libs} TIMEOUT 300)
stride_add_gtest(test_planner_kkt_ldl LABEL unit SOURCES test_kkt_ldl.cpp LIBS ${_planner_test_libs} TIMEOUT 120)
