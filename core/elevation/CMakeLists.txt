# Elevation mapping (paper Sec. III-E): fusion of depth points, hole filling (CHOLMOD), smoothing,
# slope cost and edge features (OpenCV). Pure: the perception thread in runtime/ drives it.
add_library(stride_elevation src/elevation_map.cpp src/terrain_processor.cpp)
target_include_directories(stride_elevation PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(stride_elevation PUBLIC Eigen3::Eigen PRIVATE CHOLMOD::CHOLMOD OpenCV::imgproc)
stride_target_warnings(stride_elevation)

# The planner's Terrain interface over a snapshot (needs core/terrain).
if(TARGET stride_terrain)
  add_library(stride_elevation_terrain src/height_map_terrain.cpp)
  target_link_libraries(stride_elevation_terrain PUBLIC stride_elevation stride_terrain)
  stride_target_warnings(stride_elevation_terrain)
endif()
