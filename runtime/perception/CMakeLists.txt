# The perception thread's pipeline: depth frames -> elevation map -> terrain snapshots.
add_library(stride_perception src/perception_pipeline.cpp src/snapshot_images.cpp)
target_include_directories(stride_perception PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(stride_perception PUBLIC stride_elevation stride_lcm_types PRIVATE OpenCV::imgcodecs)
stride_target_warnings(stride_perception)

# The onboard side: depth over LCM, lockstep watermark, snapshots handed to the planner.
if(TARGET stride_elevation_terrain)
  add_library(stride_perception_runtime src/perception_runtime.cpp src/scene_truth.cpp)
  target_link_libraries(stride_perception_runtime PUBLIC stride_perception stride_elevation_terrain stride_lcm_types
                        stride_scenario nlohmann_json::nlohmann_json Threads::Threads PRIVATE stride_timing stride_hal LCM::lcm)
  stride_target_warnings(stride_perception_runtime)
  # The walking stack (runtime/mpc, configured before this folder) runs the perception thread.
  # Linked from here so runtime/mpc's CMakeLists.txt stays as it is (owner: the lead).
  if(TARGET stride_mpc_task)
    target_link_libraries(stride_mpc_task PUBLIC stride_perception_runtime)
    target_compile_definitions(stride_mpc_task PUBLIC STRIDE_HAVE_PERCEPTION=1)
  endif()
endif()
