# lcm_types: *.lcm -> C++ headers (stride_lcm/*.hpp) and a Java jar for lcm-spy, at build time.
file(GLOB STRIDE_LCM_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.lcm)

set(_cpp_dir ${CMAKE_CURRENT_BINARY_DIR}/cpp)
set(_java_dir ${CMAKE_CURRENT_BINARY_DIR}/java)
set(_class_dir ${CMAKE_CURRENT_BINARY_DIR}/classes)
set(STRIDE_LCM_JAR ${CMAKE_BINARY_DIR}/share/stride_lcm_types.jar CACHE INTERNAL "")

set(_hpp)
set(_java)
set(_names)
foreach(f ${STRIDE_LCM_FILES})
  get_filename_component(n ${f} NAME_WE)
  list(APPEND _names ${n})
  list(APPEND _hpp ${_cpp_dir}/stride_lcm/${n}.hpp)
  list(APPEND _java ${_java_dir}/stride_lcm/${n}.java)
endforeach()

add_custom_command(
  OUTPUT ${_hpp}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_cpp_dir}
  COMMAND ${LCM_GEN_EXECUTABLE} --cpp --cpp-hpath ${_cpp_dir} --cpp-std c++11 ${STRIDE_LCM_FILES}
  DEPENDS ${STRIDE_LCM_FILES}
  COMMENT "lcm-gen: C++ headers for stride_lcm")

add_custom_command(
  OUTPUT ${STRIDE_LCM_JAR}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${_java_dir} ${_class_dir}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_java_dir} ${_class_dir} ${CMAKE_BINARY_DIR}/share
  COMMAND ${LCM_GEN_EXECUTABLE} --java --jpath ${_java_dir} ${STRIDE_LCM_FILES}
  COMMAND ${Java_JAVAC_EXECUTABLE} -nowarn -source 8 -target 8 -cp ${LCM_JAR} -d ${_class_dir} ${_java}
  COMMAND ${Java_JAR_EXECUTABLE} cf ${STRIDE_LCM_JAR} -C ${_class_dir} .
  DEPENDS ${STRIDE_LCM_FILES}
  COMMENT "lcm-gen + javac: ${STRIDE_LCM_JAR}")

add_custom_target(stride_lcm_codegen ALL DEPENDS ${_hpp} ${STRIDE_LCM_JAR})

add_library(stride_lcm_types INTERFACE)
add_dependencies(stride_lcm_types stride_lcm_codegen)
# Generated headers fail -Wconversion and friends: SYSTEM include.
target_include_directories(stride_lcm_types SYSTEM INTERFACE ${_cpp_dir} ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(stride_lcm_types INTERFACE LCM::lcm)
