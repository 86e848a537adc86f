# stride_target_warnings(<target>): strict warnings for the project's own code only.
# Third-party headers come in as SYSTEM includes, so they never trip these.
function(stride_target_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor)
  if(STRIDE_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# stride_add_gtest(<name> LABEL <label> SOURCES ... LIBS ...): one gtest binary, discovered by ctest.
function(stride_add_gtest name)
  cmake_parse_arguments(ARG "" "LABEL;TIMEOUT" "SOURCES;LIBS" ${ARGN})
  if(NOT ARG_LABEL)
    set(ARG_LABEL unit)
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE STRIDE_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                                             STRIDE_BINARY_DIR="${CMAKE_BINARY_DIR}")
  stride_target_warnings(${name})
  gtest_discover_tests(${name} PROPERTIES LABELS ${ARG_LABEL} TIMEOUT ${ARG_TIMEOUT}
                       DISCOVERY_TIMEOUT 60)
endfunction()

# stride_add_subdirectories(<dir>...): adds each listed folder that has a CMakeLists.txt, unless
# its path relative to the source root (e.g. core/wbc) is listed in STRIDE_SKIP (a developer's
# escape hatch while a neighbour's folder is half-written; CI never sets it).
set(STRIDE_SKIP "" CACHE STRING "Folders (relative to the source root) to leave out of the build")
function(stride_add_subdirectories)
  foreach(dir ${ARGN})
    file(RELATIVE_PATH _rel ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/${dir})
    if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${dir} AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt
       AND NOT _rel IN_LIST STRIDE_SKIP)
      add_subdirectory(${dir})
    endif()
  endforeach()
endfunction()

# stride_add_all_subdirectories(): every subfolder, <first>... before the rest (alphabetical).
function(stride_add_all_subdirectories)
  file(GLOB _dirs LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*)
  list(SORT _dirs)
  if(ARGN)
    list(REMOVE_ITEM _dirs ${ARGN})
  endif()
  stride_add_subdirectories(${ARGN} ${_dirs})
endfunction()
