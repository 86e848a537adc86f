#include "stride/runtime/perception_pipeline.hpp"

#include <algorithm>

#include <Eigen/Geometry>

#include <cmath>
#include <limits>

namespace stride::runtime {

PerceptionPipeline::PerceptionPipeline(const PerceptionConfig& config)
    : config_(config),
      map_(config.grid, config.fusion),
      processor_(config.process),
      last_frame_time_(-std::numeric_limits<double>::infinity()) {}

bool PerceptionPipeline::addFrame(const stride_lcm::depth_points_t& f, double now_s) {
  const bool sizes_ok = f.n_points >= 0 && f.n_points <= config_.max_points_per_frame &&
                        f.points.size() == static_cast<size_t>(f.n_points);
  bool pose_ok = true;
  for (double v : f.sensor_pos) pose_ok = pose_ok && std::isfinite(v);
  double qn = 0.0;
  for (double v : f.sensor_quat) {
    pose_ok = pose_ok && std::isfinite(v);
    qn += v * v;
  }
  pose_ok = pose_ok && std::abs(qn - 1.0) < 1e-3;
  if (!sizes_ok || !pose_ok) {
    ++counters_.frames_rejected_malformed;
    return false;
  }
  const double t = static_cast<double>(f.utime) * 1e-6;
  auto it = last_utime_by_sensor_.find(f.sensor_name);
  if ((it != last_utime_by_sensor_.end() && f.utime <= it->second) || now_s - t > config_.max_frame_age_s) {
    ++counters_.frames_rejected_stale;
    return false;
  }
  last_utime_by_sensor_[f.sensor_name] = f.utime;
  const Eigen::Quaterniond q(f.sensor_quat[0], f.sensor_quat[1], f.sensor_quat[2], f.sensor_quat[3]);
  const Eigen::Matrix3f R = q.normalized().toRotationMatrix().cast<float>();
  const Eigen::Vector3f p0(static_cast<float>(f.sensor_pos[0]), static_cast<float>(f.sensor_pos[1]),
                           static_cast<float>(f.sensor_pos[2]));
  world_points_.clear();
  world_points_.reserve(f.points.size());
  for (const auto& pt : f.points) {
    if (pt.size() != 3) {
      ++counters_.frames_rejected_malformed;
      return false;
    }
    world_points_.push_back(p0 + R * Eigen::Vector3f(pt[0], pt[1], pt[2]));  // NaN stays NaN, skipped by fuse
  }
  counters_.points_fused += static_cast<int64_t>(map_.fuse(world_points_, p0.cast<double>(), t));
  ++counters_.frames_fused;
  last_frame_time_ = std::max(last_frame_time_, t);
  return true;
}

namespace {
// Bilinear-free look-up: the filled height of the cell containing (x, y); NaN outside the map.
double filledAt(const elevation::TerrainSnapshot& s, double x, double y) {
  const int c = static_cast<int>(std::lround((x - s.origin_x) / s.resolution));
  const int r = static_cast<int>(std::lround((y - s.origin_y) / s.resolution));
  if (r < 0 || c < 0 || r >= s.rows || c >= s.cols) return std::numeric_limits<double>::quiet_NaN();
  return s.filled[s.index(r, c)];
}
void shiftHeights(std::vector<float>* v, float dz) {
  for (float& h : *v) h -= dz;
}
}  // namespace

std::shared_ptr<const elevation::TerrainSnapshot> PerceptionPipeline::update(double now_s, double x, double y, double yaw,
                                                                             double ground, const FootGrounds* feet) {
  map_.recenter(x, y);
  map_.age(now_s);
  ++counters_.snapshots;
  // Unknown regions relax to the feet's ground as the (biased) map sees it.
  auto snap = processor_.process(map_, x, y, yaw, ground + vertical_offset_);
  if (!config_.register_to_feet) return snap;
  if (feet && counters_.frames_fused > 0) {
    double residual[4];
    int n = 0;
    for (const FootGround& f : *feet) {
      if (!f.contact) continue;
      const double r = filledAt(*snap, f.x, f.y) - f.z;
      if (std::isfinite(r) && std::abs(r) <= config_.max_registration_m) residual[n++] = r;
    }
    if (n > 0) {
      for (int a = 1; a < n; ++a)  // insertion sort of <= 4 values
        for (int b = a; b > 0 && residual[b - 1] > residual[b]; --b) std::swap(residual[b - 1], residual[b]);
      const double median = n % 2 ? residual[n / 2] : 0.5 * (residual[n / 2 - 1] + residual[n / 2]);
      vertical_offset_ += config_.registration_gain * (median - vertical_offset_);
      max_abs_offset_ = std::max(max_abs_offset_, std::abs(vertical_offset_));
    }
  }
  if (vertical_offset_ == 0.0) return snap;
  auto corrected = std::make_shared<elevation::TerrainSnapshot>(*snap);
  const float dz = static_cast<float>(vertical_offset_);
  shiftHeights(&corrected->raw, dz);  // NaN stays NaN
  shiftHeights(&corrected->filled, dz);
  shiftHeights(&corrected->foot, dz);
  shiftHeights(&corrected->smooth, dz);
  shiftHeights(&corrected->clearance, dz);  // the swing path rows' heights too
  return corrected;
}

stride_lcm::height_map_t PerceptionPipeline::coarseMap(const elevation::TerrainSnapshot& s, int64_t utime, int64_t seq) const {
  stride_lcm::height_map_t m;
  m.utime = utime;
  m.seq = seq;
  m.map_time = s.map_time;
  const int k = std::max(1, config_.coarse_factor);
  m.rows = (s.rows + k - 1) / k;
  m.cols = (s.cols + k - 1) / k;
  m.resolution = s.resolution * k;
  m.origin_x = s.origin_x;
  m.origin_y = s.origin_y;
  m.height.assign(static_cast<size_t>(m.rows), std::vector<float>(static_cast<size_t>(m.cols)));
  for (int r = 0; r < m.rows; ++r)
    for (int c = 0; c < m.cols; ++c) m.height[static_cast<size_t>(r)][static_cast<size_t>(c)] = s.raw[s.index(r * k, c * k)];
  return m;
}

}  // namespace stride::runtime
