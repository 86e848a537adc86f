add_library(stride_planner src/task.cpp src/problem.cpp src/solution.cpp src/ipopt_solver.cpp)
target_include_directories(stride_planner PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(stride_planner PUBLIC stride_spline stride_terrain Eigen3::Eigen PRIVATE PkgConfig::IPOPT)
stride_target_warnings(stride_planner)

# The bridge from the robot description, only where the robot library exists.
if(TARGET stride_robot)
  add_library(stride_planner_robot src/robot_model.cpp)
  target_link_libraries(stride_planner_robot PUBLIC stride_planner stride_robot)
  stride_target_warnings(stride_planner_robot)
endif()
