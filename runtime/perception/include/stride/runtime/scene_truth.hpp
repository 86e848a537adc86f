#pragma once
// The scene's true heights, for evaluation only (map accuracy, foothold distance to edges in run
// summaries and tests): the runtime never plans on it. Boxes are bucketed on a 0.25 m grid so a
// query costs the few boxes around the point, not the 660 strips of a stepping course.

#include <stride/scenario/scenario.hpp>

#include <unordered_map>
#include <vector>

namespace stride::runtime {

class SceneTruth {
 public:
  explicit SceneTruth(const std::vector<scenario::Box>& boxes, double bucket_m = 0.25);
  // scenario::terrainHeight of the boxes (0 = ground plane).
  double height(double x, double y) const;
  // Horizontal distance from (x, y) to the nearest place where the true height differs from the
  // height at (x, y) by more than min_step_m (an edge); max_r_m when none is that close.
  // Sampled: 72 directions, 2 mm radial steps, then bisection to 0.1 mm.
  double distanceToEdge(double x, double y, double max_r_m = 0.2, double min_step_m = 0.01) const;
  bool flat() const { return buckets_.empty(); }

 private:
  long key(long ix, long iy) const { return ix * 1000003L + iy; }
  double bucket_;
  std::unordered_map<long, std::vector<scenario::Box>> buckets_;
};

}  // namespace stride::runtime
