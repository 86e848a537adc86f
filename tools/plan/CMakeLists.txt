# Task files (YAML/JSON) shared by stride_plan, stride_bench and the tests.
add_library(stride_task_file task_file.cpp)
target_include_directories(stride_task_file PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(stride_task_file PUBLIC stride_planner PRIVATE yaml-cpp)
stride_target_warnings(stride_task_file)

add_executable(stride_plan main.cpp)
target_link_libraries(stride_plan PRIVATE stride_task_file stride_init stride_planner_robot nlohmann_json::nlohmann_json)
target_compile_definitions(stride_plan PRIVATE STRIDE_PLOT_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/plot_plan.py")
stride_target_warnings(stride_plan)
