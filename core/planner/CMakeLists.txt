# The KKT solver Ipopt loads through its HSL loader must be a shared object (kkt_ldl.hpp).
find_path(STRIDE_AMD_INCLUDE_DIR amd.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(STRIDE_AMD_LIBRARY amd REQUIRED)
add_library(stride_kkt_ldl SHARED src/kkt_ldl.cpp)
# -fopenmp-simd: only the "omp simd" reductions of the dense kernels (no OpenMP runtime).
target_compile_options(stride_kkt_ldl PRIVATE -fopenmp-simd)
target_include_directories(stride_kkt_ldl PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include PRIVATE ${STRIDE_AMD_INCLUDE_DIR})
target_link_libraries(stride_kkt_ldl PRIVATE ${STRIDE_AMD_LIBRARY})
stride_target_warnings(stride_kkt_ldl)

add_library(stride_planner src/task.cpp src/problem.cpp src/swing_path.cpp src/solution.cpp src/ipopt_solver.cpp src/params.cpp)
target_include_directories(stride_planner PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(stride_planner PUBLIC stride_spline stride_terrain Eigen3::Eigen stride_kkt_ldl
                      PRIVATE PkgConfig::IPOPT ${CMAKE_DL_LIBS})
stride_target_warnings(stride_planner)

# The bridge from the robot description, only where the robot library exists.
if(TARGET stride_robot)
  add_library(stride_planner_robot src/robot_model.cpp)
  target_link_libraries(stride_planner_robot PUBLIC stride_planner stride_robot)
  stride_target_warnings(stride_planner_robot)
endif()
