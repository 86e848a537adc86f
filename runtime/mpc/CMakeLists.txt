# The MPC side of the runtime: plan hand-over to the WBC (PlanBuffer), the state history, the MPC
# task and the WBC's plan reference.
add_library(stride_mpc_runtime INTERFACE)
target_include_directories(stride_mpc_runtime INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)

if(TARGET stride_mpc AND EXISTS ${CMAKE_SOURCE_DIR}/runtime/onboard/CMakeLists.txt)  # links stride_onboard_core by name
  add_library(stride_mpc_task src/gait_presets.cpp src/mpc_runtime.cpp src/mpc_telemetry.cpp src/walking.cpp)
  target_link_libraries(stride_mpc_task PUBLIC stride_mpc_runtime stride_mpc stride_onboard_core stride_planner_robot
                        stride_scenario nlohmann_json::nlohmann_json)
  target_link_libraries(stride_mpc_task PUBLIC stride_lmtr)
  target_compile_definitions(stride_mpc_task PRIVATE STRIDE_MODELS_DIR="${CMAKE_SOURCE_DIR}/models")
  stride_target_warnings(stride_mpc_task)
endif()
