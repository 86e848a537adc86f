# The MPC side of the runtime: plan hand-over to the WBC, state prediction, the MPC task.
add_library(stride_mpc_runtime INTERFACE)
target_include_directories(stride_mpc_runtime INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
