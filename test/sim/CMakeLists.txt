stride_add_gtest(test_mujoco_model LABEL unit
  SOURCES test_mujoco_model.cpp
  LIBS stride_robot_mujoco mujoco::mujoco)

# The smallest HAL peer: PD on the nominal stance (also handy for smoke runs of stride_sim).
add_executable(stride_sim_pd_peer pd_peer.cpp)
target_link_libraries(stride_sim_pd_peer PRIVATE stride_robot stride_lcm_types)
stride_target_warnings(stride_sim_pd_peer)

# stride_sim as a process against the peer over LCM (udpm, ttl=0, a port per test).
stride_add_gtest(test_sim_lockstep LABEL sil TIMEOUT 240
  SOURCES test_sim_lockstep.cpp
  LIBS nlohmann_json::nlohmann_json)
add_dependencies(test_sim_lockstep stride_sim stride_sim_pd_peer)

stride_add_gtest(test_simulator LABEL unit
  SOURCES test_simulator.cpp
  LIBS stride_sim_core mujoco::mujoco)

# The robot side of the HAL through the LCM contract alone: stride_hal_check against stride_sim
# (lockstep, real time, and broken on purpose by --debug-* switches).
stride_add_gtest(test_hal_conformance LABEL sil TIMEOUT 120
  SOURCES test_hal_conformance.cpp
  LIBS nlohmann_json::nlohmann_json)
add_dependencies(test_hal_conformance stride_sim stride_hal_check)

# The sim side of the scenario's faults block (drops, delay, depth dropouts, terrain offset).
stride_add_gtest(test_sim_faults LABEL sil TIMEOUT 120
  SOURCES test_sim_faults.cpp
  LIBS stride_robot stride_lcm_types nlohmann_json::nlohmann_json Eigen3::Eigen)
add_dependencies(test_sim_faults stride_sim)

# The stand part of the SIL fault matrix (stride_sil: sim + onboard --gait stand in lockstep).
stride_add_gtest(test_stand_fault_matrix LABEL sil TIMEOUT 120
  SOURCES test_stand_fault_matrix.cpp
  LIBS nlohmann_json::nlohmann_json)
add_dependencies(test_stand_fault_matrix stride_sil stride_sim stride_onboard)
