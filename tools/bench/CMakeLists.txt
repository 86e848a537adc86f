# stride_bench: one source file per subcommand (see bench.hpp / main.cpp).
add_executable(stride_bench main.cpp planner.cpp perception.cpp wbc.cpp lmtr.cpp)
target_link_libraries(stride_bench PRIVATE stride_task_file stride_init stride_planner_robot nlohmann_json::nlohmann_json
  stride_perception stride_sim_depth stride_scenario stride_timing stride_wbc stride_sim_core LCM::lcm
  stride_lmtr_bench_lib)
target_compile_definitions(stride_bench PRIVATE STRIDE_BENCH_CASES_DIR="${CMAKE_CURRENT_SOURCE_DIR}/cases"
  STRIDE_SOURCE_ROOT="${CMAKE_SOURCE_DIR}")
stride_target_warnings(stride_bench)
