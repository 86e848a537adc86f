# Simulation in the loop: stride_sil runs stride_sim + stride_onboard over LCM in lockstep.
stride_add_gtest(test_sil LABEL sil SOURCES test_sil.cpp LIBS nlohmann_json::nlohmann_json stride_lcm_types TIMEOUT 240)
add_dependencies(test_sil stride_sil stride_sim stride_onboard)

stride_add_gtest(test_walking LABEL sil SOURCES test_walking.cpp LIBS nlohmann_json::nlohmann_json TIMEOUT 900)
add_dependencies(test_walking stride_sil stride_sim stride_onboard)

# Perceptive trot on the 6 Hz map (runtime/perception): five runs of 3.5-8 s sim time (~5 min wall
# here); the step crossings are DISABLED_ tests until the trot gets up the step.
if(TARGET stride_perception_runtime)
  stride_add_gtest(test_perceptive LABEL sil SOURCES test_perceptive.cpp
                   LIBS stride_perception_runtime stride_scenario nlohmann_json::nlohmann_json TIMEOUT 900)
  add_dependencies(test_perceptive stride_sim stride_onboard)
endif()

# LMTR on flat ground (gait lmtr, shipped flat model): 4 m, 0.7 m/s, 2.5 Hz replanning.
stride_add_gtest(test_lmtr_sil LABEL sil SOURCES test_lmtr_sil.cpp LIBS nlohmann_json::nlohmann_json TIMEOUT 300)
add_dependencies(test_lmtr_sil stride_sil stride_sim stride_onboard)
