// Perception end to end without threads: MuJoCo depth sensors on a standing robot looking at a
// 0.20 m step, frames through the LCM message type into the pipeline, the snapshot against the
// scene's true heights; bad and stale frames rejected; a dropout keeps the aged map.
#include <stride/runtime/perception_pipeline.hpp>
#include <stride/sim/depth_sensor.hpp>

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <cmath>

using namespace stride;

namespace {

constexpr double kStepX = 1.0, kRise = 0.20;
double trueHeight(double x, double) { return x >= kStepX ? kRise : 0.0; }

struct World {
  robot::RobotDescription desc = robot::RobotDescription::fromUrdfFile(robot::RobotDescription::defaultUrdfPath());
  robot::MujocoModel model;
  robot::MjDataPtr data;
  World() : model(build(desc)) {
    data = model.makeData();
    placeRobot(0.0);
  }
  void placeRobot(double x) {
    model.setBase(data.get(), robot::Vec3(x, 0, desc.srbd().nominal_base_height), Eigen::Quaterniond::Identity());
    model.setJoints(data.get(), desc.nominalJoints());
    mj_forward(model.model(), data.get());
  }
  static robot::MujocoModel build(const robot::RobotDescription& d) {
    robot::MujocoBuildOptions o;
    o.ground_plane = true;
    robot::TerrainBox box;
    box.center = robot::Vec3(kStepX + 1.5, 0.0, 0.5 * kRise);
    box.size = robot::Vec3(3.0, 6.0, kRise);
    o.boxes.push_back(box);
    return robot::MujocoModel::build(d, o);
  }
};

stride_lcm::depth_points_t toMessage(const sim::DepthFrame& f, const std::string& name, int64_t utime, int64_t seq) {
  stride_lcm::depth_points_t m;
  m.utime = utime;
  m.seq = seq;
  m.sensor_name = name;
  m.sensor_pos[0] = f.sensor_position.x();
  m.sensor_pos[1] = f.sensor_position.y();
  m.sensor_pos[2] = f.sensor_position.z();
  m.sensor_quat[0] = f.sensor_orientation.w();
  m.sensor_quat[1] = f.sensor_orientation.x();
  m.sensor_quat[2] = f.sensor_orientation.y();
  m.sensor_quat[3] = f.sensor_orientation.z();
  m.n_points = static_cast<int32_t>(f.points.size());
  for (const auto& p : f.points) m.points.push_back({p.x(), p.y(), p.z()});
  return m;
}

}  // namespace

TEST(PerceptionPipeline, MapsAStepFromSimulatedDepthWithinOneCentimetre) {
  World w;
  runtime::PerceptionPipeline pipe;
  sim::DepthSensor front(sim::frontDepthSensor(), 11), rear(sim::rearDepthSensor(), 12);
  sim::DepthFrame f;
  int64_t seq = 0;
  std::shared_ptr<const elevation::TerrainSnapshot> snap;
  for (int k = 0; k < 6; ++k) {  // one second at 6 Hz, walking 0 -> 0.25 m
    const double t = k / 6.0, x = 0.05 * k;
    w.placeRobot(x);
    const int64_t utime = static_cast<int64_t>(std::llround(t * 1e6));
    front.capture(w.model.model(), w.data.get(), w.model.index(), &f);
    ASSERT_TRUE(pipe.addFrame(toMessage(f, "front", utime, seq++), t));
    rear.capture(w.model.model(), w.data.get(), w.model.index(), &f);
    ASSERT_TRUE(pipe.addFrame(toMessage(f, "rear", utime, seq++), t));
    snap = pipe.update(t, x, 0.0, 0.0, 0.0);
  }
  double se = 0.0;
  int n = 0;
  for (int r = 0; r < snap->rows; ++r)
    for (int c = 0; c < snap->cols; ++c) {
      if (!snap->known[snap->index(r, c)]) continue;
      const double x = snap->origin_x + c * snap->resolution, y = snap->origin_y + r * snap->resolution;
      if (std::abs(x - kStepX) <= 0.5 * snap->resolution) continue;  // cells the edge crosses
      const double e = snap->raw[snap->index(r, c)] - trueHeight(x, y);
      se += e * e;
      ++n;
    }
  const double rmse = std::sqrt(se / n);
  std::printf("visible cells %d (%.0f%% of the map), RMSE %.4f m; %zu features\n", n, 100.0 * snap->knownFraction(), rmse,
              snap->features.size());
  EXPECT_GT(n, 3000);
  EXPECT_LE(rmse, 0.01);
  ASSERT_FALSE(snap->features.empty());
  EXPECT_NEAR(snap->features.front().dz, kRise, 0.03);
  EXPECT_NEAR(snap->features.front().x, kStepX, 0.04);
  EXPECT_EQ(pipe.counters().frames_fused, 12);
  const auto coarse = pipe.coarseMap(*snap, 1, 2);
  EXPECT_EQ(coarse.rows, 40);
  EXPECT_EQ(coarse.height.size(), 40u);
}

TEST(PerceptionPipeline, RejectsMalformedAndStaleFramesAndKeepsTheMapThroughADropout) {
  World w;
  runtime::PerceptionPipeline pipe;
  sim::DepthSensor front(sim::frontDepthSensor(), 3);
  sim::DepthFrame f;
  front.capture(w.model.model(), w.data.get(), w.model.index(), &f);
  auto good = toMessage(f, "front", 1000000, 1);
  ASSERT_TRUE(pipe.addFrame(good, 1.0));
  EXPECT_FALSE(pipe.addFrame(good, 1.0)) << "same utime again";
  auto older = toMessage(f, "front", 900000, 2);
  EXPECT_FALSE(pipe.addFrame(older, 1.0)) << "out of order";
  EXPECT_EQ(pipe.counters().frames_rejected_stale, 2);
  auto bad = toMessage(f, "front", 1100000, 3);
  bad.n_points += 1;
  EXPECT_FALSE(pipe.addFrame(bad, 1.1));
  auto nanpose = toMessage(f, "front", 1200000, 4);
  nanpose.sensor_quat[2] = NAN;
  EXPECT_FALSE(pipe.addFrame(nanpose, 1.2));
  EXPECT_EQ(pipe.counters().frames_rejected_malformed, 2);
  auto late = toMessage(f, "front", 1300000, 5);
  EXPECT_FALSE(pipe.addFrame(late, 2.0)) << "0.7 s old at fusion time";

  const auto before = pipe.update(1.0, 0, 0, 0, 0);
  int r, c;
  ASSERT_TRUE(pipe.map().cellOf(1.2, 0.0, &r, &c));
  const double v_before = pipe.map().variance(r, c);
  ASSERT_TRUE(std::isfinite(v_before));
  const auto after = pipe.update(3.0, 0, 0, 0, 0);  // 2 s without frames
  EXPECT_EQ(before->knownFraction(), after->knownFraction()) << "the last map is kept";
  EXPECT_NEAR(pipe.map().variance(r, c) - v_before, 2.0 * runtime::PerceptionConfig{}.fusion.process_noise_m2_per_s, 1e-7)
      << "and aged by 2 s";
  EXPECT_LT(pipe.lastFrameTime(), 1.5);
}

// Depth whose sensor poses read 5 cm high (paper Fig. 10's height offsets): the stance feet,
// standing on the true ground, expose the bias; the planner's snapshot has it removed.
TEST(PerceptionPipeline, RegistersTheMapVerticallyToTheStanceFeet) {
  constexpr double kBias = 0.05;
  World w;
  auto run = [&](bool register_to_feet, double* offset) {
    runtime::PerceptionConfig cfg;
    cfg.register_to_feet = register_to_feet;
    runtime::PerceptionPipeline pipe(cfg);
    sim::DepthSensor front(sim::frontDepthSensor(), 11), rear(sim::rearDepthSensor(), 12);
    sim::DepthFrame f;
    int64_t seq = 0;
    std::shared_ptr<const elevation::TerrainSnapshot> snap;
    runtime::FootGrounds feet;
    for (int k = 0; k < 12; ++k) {
      const double t = k / 6.0;
      const int64_t utime = static_cast<int64_t>(std::llround(t * 1e6));
      for (auto* sensor : {&front, &rear}) {
        sensor->capture(w.model.model(), w.data.get(), w.model.index(), &f);
        auto m = toMessage(f, sensor == &front ? "front" : "rear", utime, seq++);
        m.sensor_pos[2] += kBias;
        EXPECT_TRUE(pipe.addFrame(m, t));
      }
      for (int i = 0; i < 4; ++i) {
        const robot::Vec3 p = w.desc.srbd().nominal_foot_base[static_cast<size_t>(i)] +
                              robot::Vec3(0, 0, w.desc.srbd().nominal_base_height);
        feet[static_cast<size_t>(i)] = {p.x(), p.y(), p.z() - w.desc.footRadius(), true};
      }
      snap = pipe.update(t, 0.0, 0.0, 0.0, 0.0, &feet);
    }
    *offset = pipe.verticalOffset();
    // The flat ground in front of the robot (x in [0.5, 0.9]), as the planner gets it.
    double sum = 0.0;
    int n = 0;
    for (int r = 0; r < snap->rows; ++r)
      for (int c = 0; c < snap->cols; ++c) {
        const double x = snap->origin_x + c * snap->resolution, y = snap->origin_y + r * snap->resolution;
        if (x < 0.5 || x > 0.9 || std::abs(y) > 0.3 || !snap->known[snap->index(r, c)]) continue;
        sum += snap->raw[snap->index(r, c)];
        ++n;
      }
    EXPECT_GT(n, 100);
    return sum / std::max(n, 1);
  };
  double offset_on = 0.0, offset_off = 0.0;
  const double ground_on = run(true, &offset_on), ground_off = run(false, &offset_off);
  std::printf("registered: offset %.4f m, ground reads %.4f m; unregistered: ground reads %.4f m\n", offset_on,
              ground_on, ground_off);
  EXPECT_NEAR(offset_on, kBias, 0.01);
  EXPECT_NEAR(ground_on, 0.0, 0.01);
  EXPECT_EQ(offset_off, 0.0);
  EXPECT_NEAR(ground_off, kBias, 0.01) << "without registration the map keeps the sensors' bias";
}
