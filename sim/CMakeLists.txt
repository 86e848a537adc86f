# sim: the MuJoCo 2.2 simulator process (stride_sim). Depends on core/robot and lcm_types only.
add_subdirectory(depth)  # simulated depth sensors (lead)
