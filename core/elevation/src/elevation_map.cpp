#include "stride/elevation/elevation_map.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace stride::elevation {

namespace {
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
}

int GridSpec::cols() const { return static_cast<int>(std::lround(length_x / resolution)); }
int GridSpec::rows() const { return static_cast<int>(std::lround(length_y / resolution)); }

ElevationMap::ElevationMap(const GridSpec& spec, const FusionParams& params)
    : params_(params), rows_(spec.rows()), cols_(spec.cols()), res_(spec.resolution) {
  if (!(spec.resolution > 0.0) || rows_ < 4 || cols_ < 4 || rows_ > 4096 || cols_ > 4096) {
    throw std::invalid_argument("elevation map: grid spec needs resolution > 0 and 4..4096 cells per side");
  }
  const size_t n = static_cast<size_t>(rows_) * static_cast<size_t>(cols_);
  height_.assign(n, kNaN);
  variance_.assign(n, kNaN);
  stamp_.assign(n, 0.0);
  scratch_h_.resize(n);
  scratch_v_.resize(n);
  scratch_s_.resize(n);
  recenter(0.0, 0.0);
}

void ElevationMap::clear() {
  std::fill(height_.begin(), height_.end(), kNaN);
  std::fill(variance_.begin(), variance_.end(), kNaN);
  std::fill(stamp_.begin(), stamp_.end(), 0.0);
}

bool ElevationMap::cellOf(double x, double y, int* r, int* c) const {
  const long cc = std::lround((x - origin_x_) / res_);
  const long rr = std::lround((y - origin_y_) / res_);
  if (cc < 0 || rr < 0 || cc >= cols_ || rr >= rows_) return false;
  *r = static_cast<int>(rr);
  *c = static_cast<int>(cc);
  return true;
}

void ElevationMap::recenter(double x, double y) {
  // Cell centres sit on the world grid k * resolution, so heights keep their place when shifting.
  const long cx = std::lround(x / res_) - cols_ / 2;
  const long cy = std::lround(y / res_) - rows_ / 2;
  const double new_ox = static_cast<double>(cx) * res_, new_oy = static_cast<double>(cy) * res_;
  const long dc = std::lround((new_ox - origin_x_) / res_), dr = std::lround((new_oy - origin_y_) / res_);
  if (dc == 0 && dr == 0 && !height_.empty()) {
    origin_x_ = new_ox;
    origin_y_ = new_oy;
    return;
  }
  for (int r = 0; r < rows_; ++r) {
    for (int c = 0; c < cols_; ++c) {
      const long sr = r + dr, sc = c + dc;
      const size_t i = idx(r, c);
      if (sr >= 0 && sc >= 0 && sr < rows_ && sc < cols_) {
        const size_t j = idx(static_cast<int>(sr), static_cast<int>(sc));
        scratch_h_[i] = height_[j];
        scratch_v_[i] = variance_[j];
        scratch_s_[i] = stamp_[j];
      } else {
        scratch_h_[i] = kNaN;
        scratch_v_[i] = kNaN;
        scratch_s_[i] = 0.0;
      }
    }
  }
  height_.swap(scratch_h_);
  variance_.swap(scratch_v_);
  stamp_.swap(scratch_s_);
  origin_x_ = new_ox;
  origin_y_ = new_oy;
}

size_t ElevationMap::fuse(const std::vector<Eigen::Vector3f>& points, const Eigen::Vector3d& sensor, double t) {
  size_t fused = 0;
  const double thr2 = params_.outlier_mahalanobis * params_.outlier_mahalanobis;
  for (const Eigen::Vector3f& pf : points) {
    if (!pf.allFinite()) continue;
    const Eigen::Vector3d p = pf.cast<double>();
    if (p.z() < params_.min_height || p.z() > params_.max_height) continue;
    int r, c;
    if (!cellOf(p.x(), p.y(), &r, &c)) continue;
    const double range2 = (p - sensor).squaredNorm();
    const double sigma = params_.sigma_base + params_.sigma_per_m2 * range2;
    const double vm = sigma * sigma;
    const size_t i = idx(r, c);
    float& h = height_[i];
    float& v = variance_[i];
    if (!std::isfinite(h) || !(v <= params_.max_variance)) {
      h = static_cast<float>(p.z());
      v = static_cast<float>(vm);
    } else {
      const double d = p.z() - h;
      if (d * d > thr2 * (v + vm)) {
        if (d > 0.0) {  // a higher surface appeared in this cell: it wins (steps, boxes)
          h = static_cast<float>(p.z());
          v = static_cast<float>(vm);
        } else {  // lower than believed: doubt the cell so repeated evidence can take over
          v = static_cast<float>(std::min(params_.max_variance, 2.0 * v + vm));
        }
      } else {
        const double k = v / (v + vm);
        h = static_cast<float>(h + k * d);
        v = static_cast<float>((1.0 - k) * v);
      }
    }
    stamp_[i] = t;
    ++fused;
  }
  if (fused > 0) time_ = std::max(time_, t);
  return fused;
}

void ElevationMap::age(double t) {
  if (t <= aged_to_) return;
  const float dv = static_cast<float>(params_.process_noise_m2_per_s * (t - aged_to_));
  for (float& v : variance_)
    if (std::isfinite(v)) v = std::min(static_cast<float>(params_.max_variance) * 2.0f, v + dv);
  aged_to_ = t;
}

}  // namespace stride::elevation
