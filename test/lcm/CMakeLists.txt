# LCM contract tests: C++ -> Java decoding through the lcm-spy jar, and two processes over udpm.
set(_classes ${CMAKE_CURRENT_BINARY_DIR}/java_classes)
add_custom_command(
  OUTPUT ${_classes}/LcmDecodeCheck.class
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_classes}
  COMMAND ${Java_JAVAC_EXECUTABLE} -nowarn -cp ${LCM_JAR}:${STRIDE_LCM_JAR} -d ${_classes}
          ${CMAKE_CURRENT_SOURCE_DIR}/LcmDecodeCheck.java
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/LcmDecodeCheck.java ${STRIDE_LCM_JAR}
  COMMENT "javac LcmDecodeCheck")
add_custom_target(stride_lcm_java_check ALL DEPENDS ${_classes}/LcmDecodeCheck.class)

add_executable(lcm_echo_peer lcm_echo_peer.cpp)
target_link_libraries(lcm_echo_peer PRIVATE stride_lcm_types)
stride_target_warnings(lcm_echo_peer)

stride_add_gtest(test_lcm LABEL unit
  SOURCES test_lcm_types.cpp
  LIBS stride_lcm_types)
add_dependencies(test_lcm stride_lcm_java_check lcm_echo_peer)
target_compile_definitions(test_lcm PRIVATE
  STRIDE_JAVA="${Java_JAVA_EXECUTABLE}"
  STRIDE_JAVA_CP="${LCM_JAR}:${STRIDE_LCM_JAR}:${_classes}"
  STRIDE_ECHO_PEER="$<TARGET_FILE:lcm_echo_peer>")
