#pragma once
// Shared by the problem's row evaluators (problem.cpp, swing_path.cpp).

namespace stride::planner::detail {

// Counts, records or fills Jacobian entries in one fixed order: the same code path gives the
// pattern and the values, so they cannot disagree, and filling needs no search.
struct JacWriter {
  enum Mode { kCount, kStructure, kValues } mode = kCount;
  int* rows = nullptr;
  int* cols = nullptr;
  double* values = nullptr;
  int n = 0;
  void put(int r, int c, double v) {
    if (mode == kValues)
      values[n] = v;
    else if (mode == kStructure) {
      rows[n] = r;
      cols[n] = c;
    }
    ++n;
  }
};

}  // namespace stride::planner::detail
