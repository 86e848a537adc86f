#pragma once
// `stride_bench lmtr` (and stride_lmtr_bench): the decoder's time per call, and the paper's
// Fig. 7 experiment: on held-out SH tasks, each receding-horizon cycle's problem (goal = the
// final state LMTR decodes, contact timing = LMTR's) is refined from LMTR's guess and from the
// heuristic's (the naive guess on that timing, with LMTR's footholds), and the cost and primal
// infeasibility are recorded at every iteration. The next cycle starts from the LMTR-refined
// plan after one replanning period, tracked exactly (the paper's numerical trials).

#include <string>
#include <vector>

namespace stride::lmtr_tools {

// Parses the options (see the usage text it prints on error), runs, prints one JSON object per
// case (or one object with every case with --json), writes --out-json and --png if given.
// Returns the exit code.
int runLmtrBench(const std::vector<std::string>& args);

}  // namespace stride::lmtr_tools
