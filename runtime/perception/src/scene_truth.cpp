#include "stride/runtime/scene_truth.hpp"

#include <algorithm>
#include <cmath>

namespace stride::runtime {

SceneTruth::SceneTruth(const std::vector<scenario::Box>& boxes, double bucket_m) : bucket_(bucket_m) {
  for (const scenario::Box& b : boxes) {
    const double yaw = b.yaw_deg * M_PI / 180.0;
    const double ex = 0.5 * (std::abs(std::cos(yaw)) * b.size[0] + std::abs(std::sin(yaw)) * b.size[1]);
    const double ey = 0.5 * (std::abs(std::sin(yaw)) * b.size[0] + std::abs(std::cos(yaw)) * b.size[1]);
    const long x0 = static_cast<long>(std::floor((b.center[0] - ex) / bucket_)) - 1;
    const long x1 = static_cast<long>(std::floor((b.center[0] + ex) / bucket_)) + 1;
    const long y0 = static_cast<long>(std::floor((b.center[1] - ey) / bucket_)) - 1;
    const long y1 = static_cast<long>(std::floor((b.center[1] + ey) / bucket_)) + 1;
    for (long ix = x0; ix <= x1; ++ix)
      for (long iy = y0; iy <= y1; ++iy) buckets_[key(ix, iy)].push_back(b);
  }
}

double SceneTruth::height(double x, double y) const {
  if (buckets_.empty()) return 0.0;
  const auto it = buckets_.find(key(static_cast<long>(std::floor(x / bucket_)), static_cast<long>(std::floor(y / bucket_))));
  return it == buckets_.end() ? 0.0 : scenario::terrainHeight(it->second, x, y);
}

double SceneTruth::distanceToEdge(double x, double y, double max_r, double min_step) const {
  if (buckets_.empty()) return max_r;
  const double h0 = height(x, y);
  double best = max_r;
  constexpr int kDirections = 72;
  for (int k = 0; k < kDirections; ++k) {
    const double a = 2.0 * M_PI * k / kDirections, dx = std::cos(a), dy = std::sin(a);
    double inside = 0.0;
    // Up to one step past the best so far: a change just short of it is found too.
    for (int step = 1; inside < best; ++step) {
      const double r = 0.002 * step;
      if (std::abs(height(x + r * dx, y + r * dy) - h0) > min_step) {
        double lo = inside, hi = r;
        while (hi - lo > 1e-4) {
          const double m = 0.5 * (lo + hi);
          (std::abs(height(x + m * dx, y + m * dy) - h0) > min_step ? hi : lo) = m;
        }
        best = std::min(best, hi);
        break;
      }
      inside = r;
    }
  }
  return best;
}

}  // namespace stride::runtime
