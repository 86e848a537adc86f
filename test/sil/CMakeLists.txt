# Simulation in the loop: stride_sil runs stride_sim + stride_onboard over LCM in lockstep.
stride_add_gtest(test_sil LABEL sil SOURCES test_sil.cpp LIBS nlohmann_json::nlohmann_json stride_lcm_types TIMEOUT 240)
add_dependencies(test_sil stride_sil stride_sim stride_onboard)

stride_add_gtest(test_walking LABEL sil SOURCES test_walking.cpp LIBS nlohmann_json::nlohmann_json TIMEOUT 900)
add_dependencies(test_walking stride_sil stride_sim stride_onboard)

# Perceptive trot on the 6 Hz map (runtime/perception): five runs of 3.5-8 s sim time (~5 min wall
# here).
if(TARGET stride_perception_runtime)
  stride_add_gtest(test_perceptive LABEL sil SOURCES test_perceptive.cpp
                   LIBS stride_perception_runtime stride_scenario nlohmann_json::nlohmann_json TIMEOUT 900)
  add_dependencies(test_perceptive stride_sim stride_onboard)
endif()

# The trot under faults (issue #8's fault matrix, MPC cases): three runs of 10 s sim time.
stride_add_gtest(test_trot_faults LABEL sil SOURCES test_trot_faults.cpp LIBS nlohmann_json::nlohmann_json TIMEOUT 600)
add_dependencies(test_trot_faults stride_sil stride_sim stride_onboard)
stride_add_gtest(test_walk_gait LABEL sil SOURCES test_walk_gait.cpp LIBS nlohmann_json::nlohmann_json TIMEOUT 600)
add_dependencies(test_walk_gait stride_sil stride_sim stride_onboard)
