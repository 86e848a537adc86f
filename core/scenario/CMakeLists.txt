# stride_scenario: scenario files (YAML) -> a plain struct, terrain expanded to boxes.
add_library(stride_scenario src/scenario.cpp)
target_include_directories(stride_scenario PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(stride_scenario PRIVATE yaml-cpp)
stride_target_warnings(stride_scenario)
