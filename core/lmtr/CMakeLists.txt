# stride_lmtr: LMTR's onboard side (decoder, latent look-up, initializer) and its file formats
# (expert dataset, model). Eigen only: no training library is linked here.
add_library(stride_lmtr src/crc32.cpp src/dataset.cpp src/model.cpp src/decoder.cpp)
target_include_directories(stride_lmtr PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(stride_lmtr PUBLIC Eigen3::Eigen PRIVATE nlohmann_json::nlohmann_json)
stride_target_warnings(stride_lmtr)
