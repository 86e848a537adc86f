# core: pure, deterministic, single-threaded libraries (no LCM, clocks or threads).
# Order matters: a module only links modules added before it.
foreach(module robot scenario spline terrain planner init wbc)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
