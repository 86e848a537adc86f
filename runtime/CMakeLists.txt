# runtime: threads, clocks, HAL, buffers, timing audit and the onboard executable.
stride_add_all_subdirectories(hal)
