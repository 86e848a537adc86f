# core/wbc: the whole-body controller (one weighted QP per 400 Hz tick, ProxSuite dense ProxQP),
# its rigid-body model (MuJoCo functions on the controller's own mjModel), contact logic and the
# stand / scripted base-motion references. Pure and single-threaded: no clocks, threads or LCM.
add_library(stride_wbc
  src/controller_model.cpp
  src/task_qp.cpp
  src/whole_body_controller.cpp
  src/contact_logic.cpp
  src/stand_reference.cpp
  src/actuation_delay.cpp)
target_include_directories(stride_wbc PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(stride_wbc PUBLIC Eigen3::Eigen stride_robot stride_robot_mujoco PRIVATE mujoco::mujoco)
# ProxSuite is heavy to compile (~20 s): only task_qp.cpp includes it.
set_source_files_properties(src/task_qp.cpp PROPERTIES COMPILE_OPTIONS "-Wno-shadow")
target_link_libraries(stride_wbc PRIVATE ProxSuite::dense)
stride_target_warnings(stride_wbc)
