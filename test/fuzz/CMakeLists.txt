# Fuzzed LCM input against stride_sim and stride_onboard running against each other (real time).
stride_add_gtest(test_lcm_fuzz LABEL sil TIMEOUT 240
  SOURCES test_lcm_fuzz.cpp
  LIBS stride_hal stride_lcm_types LCM::lcm nlohmann_json::nlohmann_json Threads::Threads)
add_dependencies(test_lcm_fuzz stride_sim stride_onboard)

# lcm-gen's string decoding throws on a forged length; decodeUntrusted turns that into 'malformed'.
stride_add_gtest(test_lcm_decode LABEL unit
  SOURCES test_lcm_decode.cpp
  LIBS stride_hal stride_lcm_types)
