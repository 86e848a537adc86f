# runtime: threads, clocks, HAL, buffers, timing audit and the onboard executable.
# Subfolders with a CMakeLists.txt are added in this order, then any others alphabetically.
set(_ordered hal)
file(GLOB _dirs LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*)
list(REMOVE_ITEM _dirs ${_ordered})
foreach(dir ${_ordered} ${_dirs})
  if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${dir} AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
