# The onboard runtime: the 400 Hz WBC thread on the HAL, periodic tasks released on the runtime
# clock (telemetry now; MPC and perception next), timing statistics on STRIDE_TIMING.
add_library(stride_onboard_core src/periodic_task.cpp src/wbc_loop.cpp src/telemetry.cpp src/onboard.cpp)
target_include_directories(stride_onboard_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(stride_onboard_core PUBLIC stride_wbc stride_hal stride_clock stride_timing stride_scenario
                      stride_lcm_types Threads::Threads PRIVATE nlohmann_json::nlohmann_json)
stride_target_warnings(stride_onboard_core)

add_executable(stride_onboard src/main.cpp)
target_link_libraries(stride_onboard PRIVATE stride_onboard_core nlohmann_json::nlohmann_json)
stride_target_warnings(stride_onboard)
if(TARGET stride_mpc_task)  # walk / trot (runtime/mpc)
  target_link_libraries(stride_onboard PRIVATE stride_mpc_task)
  target_compile_definitions(stride_onboard PRIVATE STRIDE_HAVE_MPC=1)
endif()
