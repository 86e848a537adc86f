#pragma once
// `stride_bench lmtr` (and stride_lmtr_bench): the decoder's time per call, and the paper's
// Fig. 7 experiment: on held-out SH tasks, each receding-horizon cycle's problem (goal = the
// final state LMTR decodes, contact timing = LMTR's) is refined from LMTR's guess and from the
// heuristic's (the base linearly interpolated from the start to that final state, LMTR's timing
// and footholds), and the cost and primal infeasibility are recorded at every iteration. The
// cycles are the segments of held-out expert chains (--chain expert, default: the training
// data's generator with a seed the model was not trained on, which the bench checks against the
// model's metadata), or follow the LMTR-refined plan (--chain lmtr, the paper's numerical
// trials). The JSON's "measured" field says what the figures are.

#include <string>
#include <vector>

namespace stride::lmtr_tools {

// Parses the options (see the usage text it prints on error), runs, prints one JSON object per
// case (or one object with every case with --json), writes --out-json and --png if given.
// Returns the exit code.
int runLmtrBench(const std::vector<std::string>& args);

}  // namespace stride::lmtr_tools
