// The simulated depth sensor sees the scene, not the robot, and is seeded.
#include <stride/sim/depth_sensor.hpp>

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

using namespace stride;

namespace {
struct Scene {
  robot::RobotDescription desc = robot::RobotDescription::fromUrdfFile(robot::RobotDescription::defaultUrdfPath());
  robot::MujocoModel model;
  robot::MjDataPtr data;
  Scene() : model(build(desc)) {
    data = model.makeData();
    model.setBase(data.get(), robot::Vec3(0, 0, desc.srbd().nominal_base_height), Eigen::Quaterniond::Identity());
    model.setJoints(data.get(), desc.nominalJoints());
    mj_forward(model.model(), data.get());
  }
  static robot::MujocoModel build(const robot::RobotDescription& d) {
    robot::MujocoBuildOptions o;
    o.ground_plane = true;
    robot::TerrainBox box;
    box.center = robot::Vec3(1.5, 0.0, 0.1);
    box.size = robot::Vec3(1.0, 3.0, 0.2);
    o.boxes.push_back(box);
    return robot::MujocoModel::build(d, o);
  }
};
}  // namespace

TEST(DepthSensor, SeesGroundAndBoxButNotTheRobot) {
  Scene s;
  sim::DepthSensorConfig cfg = sim::frontDepthSensor();
  cfg.noise_per_m2 = 0.0;
  cfg.dropout_probability = 0.0;
  sim::DepthSensor sensor(cfg, 1);
  sim::DepthFrame f;
  sensor.capture(s.model.model(), s.data.get(), s.model.index(), &f);
  int ground = 0, top = 0, face = 0, other = 0, missing = 0;
  for (const auto& p : f.points) {
    if (!p.allFinite()) {
      ++missing;
      continue;
    }
    const Eigen::Vector3d w = f.sensor_position + f.sensor_orientation * p.cast<double>();
    if (std::abs(w.z()) < 1e-6) ++ground;
    else if (std::abs(w.z() - 0.2) < 1e-6 && w.x() >= 1.0 - 1e-6) ++top;
    else if (std::abs(w.x() - 1.0) < 1e-6 && w.z() > 0 && w.z() < 0.2) ++face;
    else ++other;
  }
  std::printf("ground %d, box top %d, box face %d, other %d, beyond range %d of %zu rays\n", ground, top, face, other, missing,
              f.points.size());
  EXPECT_EQ(other, 0) << "every hit lies on the ground or the box";
  EXPECT_GT(ground, 500);
  EXPECT_GT(top, 200);
  EXPECT_GT(face, 20);
  EXPECT_NEAR(f.sensor_position.x(), 0.46165, 1e-9);
}

TEST(DepthSensor, NoiseAndDropoutsAreSeeded) {
  Scene s;
  sim::DepthSensor a(sim::frontDepthSensor(), 7), b(sim::frontDepthSensor(), 7), c(sim::frontDepthSensor(), 8);
  sim::DepthFrame fa, fb, fc;
  a.capture(s.model.model(), s.data.get(), s.model.index(), &fa);
  b.capture(s.model.model(), s.data.get(), s.model.index(), &fb);
  c.capture(s.model.model(), s.data.get(), s.model.index(), &fc);
  int nan_a = 0, same_ab = 0, same_ac = 0;
  for (size_t k = 0; k < fa.points.size(); ++k) {
    nan_a += fa.points[k].allFinite() ? 0 : 1;
    same_ab += (fa.points[k] == fb.points[k]) || (!fa.points[k].allFinite() && !fb.points[k].allFinite());
    same_ac += fa.points[k] == fc.points[k];
  }
  EXPECT_EQ(same_ab, static_cast<int>(fa.points.size()));
  EXPECT_LT(same_ac, static_cast<int>(fa.points.size()) / 2);
  EXPECT_GT(nan_a, 10) << "1% dropouts expected";
}

TEST(DepthSensor, RearSensorLooksBackwards) {
  Scene s;
  sim::DepthSensorConfig cfg = sim::rearDepthSensor();
  cfg.dropout_probability = 0.0;
  sim::DepthSensor sensor(cfg, 1);
  sim::DepthFrame f;
  sensor.capture(s.model.model(), s.data.get(), s.model.index(), &f);
  int behind = 0, finite = 0;
  for (const auto& p : f.points) {
    if (!p.allFinite()) continue;
    ++finite;
    const Eigen::Vector3d w = f.sensor_position + f.sensor_orientation * p.cast<double>();
    behind += w.x() < -0.4;
  }
  EXPECT_GT(finite, 500);
  EXPECT_EQ(behind, finite);
}
