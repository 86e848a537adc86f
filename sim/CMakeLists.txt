# sim: the MuJoCo 2.2 simulator process (stride_sim). Depends on core/robot, core/scenario and
# lcm_types only, never on runtime.
add_subdirectory(depth)  # simulated depth sensors (lead)
find_library(STRIDE_EGL_LIBRARY EGL REQUIRED)
find_library(STRIDE_OPENGL_LIBRARY OpenGL REQUIRED)

# The physics side without LCM or clocks, so tests can drive it tick by tick.
add_library(stride_sim_core src/simulator.cpp)
target_include_directories(stride_sim_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(stride_sim_core PUBLIC stride_robot_mujoco stride_scenario stride_lcm_types mujoco::mujoco)
stride_target_warnings(stride_sim_core)

add_executable(stride_sim src/main.cpp src/renderer.cpp)
target_link_libraries(stride_sim PRIVATE stride_sim_core stride_sim_depth nlohmann_json::nlohmann_json
  OpenCV::core OpenCV::imgproc OpenCV::imgcodecs
  ${STRIDE_EGL_LIBRARY} ${STRIDE_OPENGL_LIBRARY} ${CMAKE_DL_LIBS} Threads::Threads)
stride_target_warnings(stride_sim)
