// stride_bench lmtr: LMTR's decoder time and the paper's Fig. 7 comparison (see
// tools/lmtr/include/stride/lmtr_tools/lmtr_bench.hpp; the same as stride_lmtr_bench).
// Registration (bench.hpp, kSubcommands, CMakeLists: link stride_lmtr_bench_lib) is the
// bench owner's.
#include "bench.hpp"

#include <stride/lmtr_tools/lmtr_bench.hpp>

#include <string>
#include <vector>

namespace stride::bench {

int runLmtr(int argc, char** argv) {
  return lmtr_tools::runLmtrBench(std::vector<std::string>(argv, argv + argc));
}

}  // namespace stride::bench
