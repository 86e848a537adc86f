// stride_lmtr_bench: the `stride_bench lmtr` case as a standalone program (same options, same JSON).
#include <stride/lmtr_tools/lmtr_bench.hpp>

int main(int argc, char** argv) {
  return stride::lmtr_tools::runLmtrBench(std::vector<std::string>(argv + 1, argv + argc));
}
