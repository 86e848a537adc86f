# LMTR tools: sharded dataset generation (a shared pool), the synthetic dataset for pipeline
# tests, the expert generator (needs the planner), and the Python training script beside them.
add_library(stride_lmtr_tools src/shard_pool.cpp)
target_include_directories(stride_lmtr_tools PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(stride_lmtr_tools PUBLIC stride_lmtr)
stride_target_warnings(stride_lmtr_tools)

add_executable(stride_lmtr_synth src/lmtr_synth_main.cpp)
target_link_libraries(stride_lmtr_synth PRIVATE stride_lmtr_tools)
stride_target_warnings(stride_lmtr_synth)

# Expert generation needs the planner (and its robot bridge).
if(TARGET stride_planner_robot AND TARGET stride_init)
  add_library(stride_lmtr_expert src/expert.cpp)
  target_link_libraries(stride_lmtr_expert PUBLIC stride_lmtr_tools stride_lmtr stride_planner PRIVATE stride_init)
  stride_target_warnings(stride_lmtr_expert)

  # The `lmtr` case of stride_bench (a library, so stride_bench's subcommand is one call).
  add_library(stride_lmtr_bench_lib src/lmtr_bench.cpp)
  target_link_libraries(stride_lmtr_bench_lib PUBLIC stride_lmtr_expert PRIVATE stride_planner_robot stride_init
                        nlohmann_json::nlohmann_json)
  target_compile_definitions(stride_lmtr_bench_lib PRIVATE
                             STRIDE_LMTR_PLOT_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/plot_fig7.py")
  stride_target_warnings(stride_lmtr_bench_lib)
  add_executable(stride_lmtr_bench src/lmtr_bench_main.cpp)
  target_link_libraries(stride_lmtr_bench PRIVATE stride_lmtr_bench_lib)
  stride_target_warnings(stride_lmtr_bench)

  add_executable(stride_lmtr_gen src/lmtr_gen_main.cpp)
  target_link_libraries(stride_lmtr_gen PRIVATE stride_lmtr_expert stride_planner_robot)
  stride_target_warnings(stride_lmtr_gen)
endif()

# The runtime's MPC loop without physics, tracked nominally (diagnosis of LMTR in the MPC).
if(TARGET stride_mpc AND TARGET stride_planner_robot)
  add_executable(stride_lmtr_replay src/lmtr_replay_main.cpp)
  target_link_libraries(stride_lmtr_replay PRIVATE stride_lmtr stride_mpc stride_planner_robot nlohmann_json::nlohmann_json)
  target_compile_definitions(stride_lmtr_replay PRIVATE STRIDE_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
  stride_target_warnings(stride_lmtr_replay)
endif()
