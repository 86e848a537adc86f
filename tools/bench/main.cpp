// stride_bench <subcommand> [options] --json
// To add a subcommand: write tools/bench/<name>.cpp with `int run<Name>(int, char**)`, declare it
// in bench.hpp, add a row to kSubcommands and the file to CMakeLists.txt.
#include "bench.hpp"

#include <cstring>
#include <iostream>

namespace {
const stride::bench::Subcommand kSubcommands[] = {
    {"planner", "trajectory optimizer on the benchmark tasks (tools/bench/cases)", stride::bench::runPlanner},
    {"perception", "perception update per 6 Hz cycle on simulated depth of a stepping course", stride::bench::runPerception},
    {"lmtr", "LMTR decoder time and the paper's Fig. 7 (LMTR against the heuristic per refinement iteration)",
     stride::bench::runLmtr},
    {"wbc", "whole-body controller QP build and solve per tick on recorded states", stride::bench::runWbc},
};

int usage() {
  std::cerr << "usage: stride_bench <subcommand> [options] --json\nsubcommands:\n";
  for (const auto& s : kSubcommands) std::cerr << "  " << s.name << "  " << s.help << "\n";
  return 2;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return usage();
  for (const auto& s : kSubcommands)
    if (std::strcmp(argv[1], s.name) == 0) return s.run(argc - 2, argv + 2);
  std::cerr << "stride_bench: unknown subcommand '" << argv[1] << "'\n";
  return usage();
}
