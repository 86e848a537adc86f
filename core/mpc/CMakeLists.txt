# Receding-horizon logic of the MPC (paper Sec. III-B, III-D): prediction, next task, heuristic
# guess, plan -> controller reference. Pure; the runtime's MPC thread drives it.
if(TARGET stride_planner AND TARGET stride_init AND TARGET stride_wbc)
  add_library(stride_mpc src/receding_horizon.cpp src/mpc_controller.cpp)
  target_include_directories(stride_mpc PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(stride_mpc PUBLIC stride_planner stride_init stride_robot stride_wbc)
  stride_target_warnings(stride_mpc)
endif()
