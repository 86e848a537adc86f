#pragma once
// A RealSense-like depth sensor made with mj_ray against the simulated scene: a grid of rays over
// the field of view from a pose fixed on the base, seeded range noise growing with range^2, and
// dropouts. Rays that hit the robot itself pass through it (a real camera's self-filter).

#include <stride/robot/mujoco_model.hpp>

#include <Eigen/Geometry>

#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace stride::sim {

struct DepthSensorConfig {
  std::string name = "front";
  Eigen::Vector3d position_base{0.46165, 0.0, -0.0292};  // ANYmal C's front depth camera mount
  double yaw_deg = 0.0;                                   // about base z (rear: 180)
  double pitch_down_deg = 30.0;
  double hfov_deg = 87.0;
  double vfov_deg = 58.0;
  int width = 80;    // rays across
  int height = 48;   // rays down
  double min_range = 0.2;  // m
  double max_range = 3.0;  // m
  double noise_per_m2 = 0.002;  // range noise sigma (m) per m^2 of range
  double dropout_probability = 0.01;
  double rate_hz = 6.0;
};

DepthSensorConfig frontDepthSensor();
DepthSensorConfig rearDepthSensor();

struct DepthFrame {
  Eigen::Vector3d sensor_position = Eigen::Vector3d::Zero();  // world
  Eigen::Quaterniond sensor_orientation = Eigen::Quaterniond::Identity();  // world; x forward, y left, z up
  std::vector<Eigen::Vector3f> points;  // sensor frame; NaN for dropouts and rays beyond max_range
};

class DepthSensor {
 public:
  DepthSensor(const DepthSensorConfig& config, uint64_t seed);
  // Casts every ray in the current state of d (after mj_forward or mj_step). Preallocated: no
  // allocation after the first call.
  void capture(const mjModel* m, mjData* d, const robot::MujocoIndex& index, DepthFrame* frame);
  const DepthSensorConfig& config() const { return config_; }

 private:
  DepthSensorConfig config_;
  std::vector<Eigen::Vector3d> directions_;  // unit rays, sensor frame
  std::mt19937_64 rng_;
};

}  // namespace stride::sim
