stride_add_gtest(test_audit LABEL unit
  SOURCES test_timing_recorder.cpp test_stride_audit.cpp
  LIBS stride_timing stride_lcm_types nlohmann_json::nlohmann_json Threads::Threads)
add_dependencies(test_audit stride_audit)
target_compile_definitions(test_audit PRIVATE STRIDE_AUDIT_BIN="$<TARGET_FILE:stride_audit>")
