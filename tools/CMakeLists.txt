# tools: command-line programs (robot info, planner, benchmarks, SIL) beside the shell scripts.
stride_add_all_subdirectories()
