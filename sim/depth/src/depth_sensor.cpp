#include "stride/sim/depth_sensor.hpp"

#include <mujoco/mujoco.h>

#include <cmath>
#include <limits>

namespace stride::sim {

namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;

// Seeded draws from the raw 64-bit stream with an explicit mapping, so the noise is the same on
// every standard library (std::normal_distribution's algorithm is implementation-defined).
double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0); }
double gaussian(std::mt19937_64& rng) {
  const double u1 = std::max(uniform01(rng), 1e-300), u2 = uniform01(rng);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * 3.14159265358979323846 * u2);
}
}  // namespace

DepthSensorConfig frontDepthSensor() { return DepthSensorConfig{}; }

DepthSensorConfig rearDepthSensor() {
  DepthSensorConfig c;
  c.name = "rear";
  c.position_base = Eigen::Vector3d(-0.46165, 0.0, -0.0292);
  c.yaw_deg = 180.0;
  return c;
}

DepthSensor::DepthSensor(const DepthSensorConfig& config, uint64_t seed) : config_(config), rng_(seed) {
  if (config.width < 2 || config.height < 2 || !(config.hfov_deg > 0 && config.hfov_deg < 170) ||
      !(config.vfov_deg > 0 && config.vfov_deg < 170) || !(config.max_range > config.min_range)) {
    throw std::invalid_argument("depth sensor '" + config.name + "': bad resolution, field of view or range");
  }
  const double tx = std::tan(0.5 * config.hfov_deg * kDeg), ty = std::tan(0.5 * config.vfov_deg * kDeg);
  for (int v = 0; v < config.height; ++v) {
    for (int u = 0; u < config.width; ++u) {
      // Pinhole grid: equal steps on the image plane, x forward, y left, z up.
      const double py = tx * (1.0 - 2.0 * u / (config.width - 1.0));
      const double pz = ty * (1.0 - 2.0 * v / (config.height - 1.0));
      directions_.push_back(Eigen::Vector3d(1.0, py, pz).normalized());
    }
  }
}

void DepthSensor::capture(const mjModel* m, mjData* d, const robot::MujocoIndex& index, DepthFrame* frame) {
  const int b = index.base_body;
  const Eigen::Vector3d base_pos(d->xpos[3 * b], d->xpos[3 * b + 1], d->xpos[3 * b + 2]);
  const Eigen::Quaterniond base_q(d->xquat[4 * b], d->xquat[4 * b + 1], d->xquat[4 * b + 2], d->xquat[4 * b + 3]);
  const Eigen::Quaterniond mount(Eigen::AngleAxisd(config_.yaw_deg * kDeg, Eigen::Vector3d::UnitZ()) *
                                 Eigen::AngleAxisd(config_.pitch_down_deg * kDeg, Eigen::Vector3d::UnitY()));
  frame->sensor_orientation = (base_q * mount).normalized();
  frame->sensor_position = base_pos + base_q * config_.position_base;
  const Eigen::Matrix3d R = frame->sensor_orientation.toRotationMatrix();
  frame->points.resize(directions_.size());
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (size_t k = 0; k < directions_.size(); ++k) {
    const Eigen::Vector3d dir = R * directions_[k];
    mjtNum start[3] = {frame->sensor_position.x(), frame->sensor_position.y(), frame->sensor_position.z()};
    const mjtNum vec[3] = {dir.x(), dir.y(), dir.z()};
    double travelled = 0.0, range = -1.0;
    for (int pass = 0; pass < 8; ++pass) {  // step through robot geoms the ray meets
      int geom = -1;
      const double t = mj_ray(m, d, start, vec, nullptr, 1, -1, &geom);
      if (t < 0.0 || geom < 0) break;
      travelled += t;
      if (!index.isRobotGeom(m, geom)) {
        range = travelled;
        break;
      }
      for (int i = 0; i < 3; ++i) start[i] += (t + 1e-4) * vec[i];
      travelled += 1e-4;
    }
    const bool dropout = uniform01(rng_) < config_.dropout_probability;
    const double noise = gaussian(rng_) * config_.noise_per_m2 * range * range;
    if (range < config_.min_range || range > config_.max_range || dropout) {
      frame->points[k] = Eigen::Vector3f(nan, nan, nan);
    } else {
      frame->points[k] = ((range + noise) * directions_[k]).cast<float>();
    }
  }
}

}  // namespace stride::sim
