# core: pure, deterministic, single-threaded libraries (no LCM, clocks or threads).
stride_add_subdirectories(robot scenario spline terrain elevation planner init lmtr wbc mpc)
