# The perception thread's pipeline: depth frames -> elevation map -> terrain snapshots.
add_library(stride_perception src/perception_pipeline.cpp src/snapshot_images.cpp)
target_include_directories(stride_perception PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(stride_perception PUBLIC stride_elevation stride_lcm_types PRIVATE OpenCV::imgcodecs)
stride_target_warnings(stride_perception)
