# Unit tests per core module (label unit) and simulation-in-the-loop tests (label sil).
foreach(dir robot lcm scenario spline terrain planner init wbc runtime sim sil)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
