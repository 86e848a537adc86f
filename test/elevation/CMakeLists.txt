stride_add_gtest(test_elevation LABEL unit
  SOURCES test_elevation.cpp
  LIBS stride_elevation)

if(TARGET stride_elevation_terrain)
  stride_add_gtest(test_height_map_terrain LABEL unit
    SOURCES test_height_map_terrain.cpp
    LIBS stride_elevation_terrain)
endif()
