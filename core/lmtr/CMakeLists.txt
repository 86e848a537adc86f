# stride_lmtr: LMTR's onboard side (decoder, latent look-up, initializer) and its file formats
# (expert dataset, model). Eigen only: no training library is linked here.
set(_lmtr_sources src/crc32.cpp src/dataset.cpp src/model.cpp src/decoder.cpp)
# Task/segment encoding and the initializer need the planner and the heuristic initializer.
if(TARGET stride_planner AND TARGET stride_init)
  list(APPEND _lmtr_sources src/segment.cpp src/initializer.cpp)
endif()
add_library(stride_lmtr ${_lmtr_sources})
target_include_directories(stride_lmtr PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(stride_lmtr PUBLIC Eigen3::Eigen PRIVATE nlohmann_json::nlohmann_json)
if(TARGET stride_planner AND TARGET stride_init)
  target_link_libraries(stride_lmtr PUBLIC stride_planner PRIVATE stride_init)
endif()
stride_target_warnings(stride_lmtr)
