# Unit tests per core module (label unit) and simulation-in-the-loop tests (label sil).
stride_add_all_subdirectories(robot lcm)
