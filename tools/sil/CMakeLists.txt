# stride_sil: the simulator and the onboard runtime as two processes over LCM in lockstep, one
# scenario run, one JSON report.
add_executable(stride_sil main.cpp)
target_link_libraries(stride_sil PRIVATE stride_scenario stride_lcm_types LCM::lcm nlohmann_json::nlohmann_json
                      Threads::Threads)
target_compile_definitions(stride_sil PRIVATE STRIDE_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
stride_target_warnings(stride_sil)
# It starts these (the recorder with --log).
add_dependencies(stride_sil stride_sim stride_onboard stride_record)
