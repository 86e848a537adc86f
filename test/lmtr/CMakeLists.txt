stride_add_gtest(test_lmtr_formats LABEL unit
  SOURCES test_lmtr_formats.cpp
  LIBS stride_lmtr)
stride_add_gtest(test_lmtr_alloc LABEL unit
  SOURCES test_lmtr_alloc.cpp
  LIBS stride_lmtr)
stride_add_gtest(test_lmtr_cvae_synthetic LABEL unit TIMEOUT 240
  SOURCES test_lmtr_cvae_synthetic.cpp
  LIBS stride_lmtr stride_lmtr_tools nlohmann_json::nlohmann_json)
add_dependencies(test_lmtr_cvae_synthetic stride_lmtr_synth)
if(TARGET stride_lmtr_expert)
  stride_add_gtest(test_lmtr_segment LABEL unit
    SOURCES test_lmtr_segment.cpp
    LIBS stride_lmtr stride_lmtr_expert stride_planner_robot stride_init)
endif()
if(TARGET stride_lmtr_gen)
  stride_add_gtest(test_lmtr_pipeline LABEL unit TIMEOUT 600
    SOURCES test_lmtr_pipeline.cpp
    LIBS stride_lmtr stride_lmtr_expert stride_planner_robot stride_init nlohmann_json::nlohmann_json)
  add_dependencies(test_lmtr_pipeline stride_lmtr_gen)
endif()
if(TARGET stride_mpc AND TARGET stride_planner_robot)
  stride_add_gtest(test_lmtr_mpc_adapter LABEL unit
    SOURCES test_lmtr_mpc_adapter.cpp
    LIBS stride_lmtr stride_mpc stride_planner_robot)
  stride_add_gtest(test_lmtr_mpc_guess LABEL unit TIMEOUT 300
    SOURCES test_lmtr_mpc_guess.cpp
    LIBS stride_lmtr stride_mpc stride_planner_robot)
endif()
if(TARGET stride_planner_robot AND TARGET stride_init)
  stride_add_gtest(test_lmtr_models LABEL unit
    SOURCES test_lmtr_models.cpp
    LIBS stride_lmtr stride_planner_robot)
endif()
if(TARGET stride_onboard)
  stride_add_gtest(test_lmtr_onboard_link LABEL unit SOURCES test_lmtr_onboard_link.cpp)
  add_dependencies(test_lmtr_onboard_link stride_onboard)
endif()
if(TARGET stride_lmtr_bench_lib)
  stride_add_gtest(test_lmtr_bench LABEL unit
    SOURCES test_lmtr_bench.cpp
    LIBS stride_lmtr_bench_lib nlohmann_json::nlohmann_json)
endif()
add_test(NAME LmtrTrain.NormalizationFloorsRoundOffEntries
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_train_normalization.py)
set_tests_properties(LmtrTrain.NormalizationFloorsRoundOffEntries PROPERTIES LABELS unit TIMEOUT 120)
add_test(NAME LmtrFig7.PoolingCountsNeverAsCapPlusOneAndRefusesMixedBlocks
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_pool_fig7.py)
set_tests_properties(LmtrFig7.PoolingCountsNeverAsCapPlusOneAndRefusesMixedBlocks PROPERTIES LABELS unit TIMEOUT 120)
if(TARGET stride_lmtr_replay)
  add_test(NAME LmtrReplay.DefaultsToTheRuntimeModelAndAppliesPlannerOverrides
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_lmtr_replay.py $<TARGET_FILE:stride_lmtr_replay>)
  set_tests_properties(LmtrReplay.DefaultsToTheRuntimeModelAndAppliesPlannerOverrides PROPERTIES LABELS unit TIMEOUT 300)
endif()
