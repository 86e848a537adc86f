// The onboard perception's receive side and release rule over real LCM (loopback): frames
// stamped <= t are fused at release t and later ones wait; in lockstep a release waits for the
// state stream to pass t (the watermark), so late frames are never missed; a dropout keeps the
// map and is counted; the fault window discards frames; the MPC side sees the map's age.
#include <stride/runtime/perception_runtime.hpp>
#include <stride/runtime/scene_truth.hpp>

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>
#include <stride_lcm/channels.hpp>

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <thread>

using namespace stride;

namespace {

std::string url() { return "udpm://239.255.76.67:" + std::to_string(50000 + getpid() % 9000) + "?ttl=0"; }

// A sensor 0.5 m above (x0, 0) with the world's orientation, seeing a flat 1 m x 1 m patch at
// height h (points in the sensor frame).
stride_lcm::depth_points_t frame(const std::string& name, double t, double x0, double h, int64_t seq) {
  stride_lcm::depth_points_t m;
  m.utime = static_cast<int64_t>(std::llround(t * 1e6));
  m.seq = seq;
  m.sensor_name = name;
  m.sensor_pos[0] = x0;
  m.sensor_pos[1] = 0.0;
  m.sensor_pos[2] = 0.5;
  m.sensor_quat[0] = 1.0;
  m.sensor_quat[1] = m.sensor_quat[2] = m.sensor_quat[3] = 0.0;
  for (double dx = -0.5; dx <= 0.5; dx += 0.02)
    for (double dy = -0.5; dy <= 0.5; dy += 0.02) m.points.push_back({static_cast<float>(dx), static_cast<float>(dy), static_cast<float>(h - 0.5)});
  m.n_points = static_cast<int32_t>(m.points.size());
  return m;
}

stride_lcm::robot_state_t state(double t, int64_t seq) {
  stride_lcm::robot_state_t s{};
  s.utime = static_cast<int64_t>(std::llround(t * 1e6));
  s.seq = seq;
  s.base_quat[0] = 1.0;
  return s;
}

struct Fixture {
  lcm::LCM pub{url()};
  runtime::PerceptionRuntime perception;
  explicit Fixture(const runtime::PerceptionRuntimeConfig& c)
      : perception(c, [](double, runtime::PerceptionPose* p) {
          *p = runtime::PerceptionPose{};
          return true;
        }) {
    perception.start();
  }
};

runtime::PerceptionRuntimeConfig config(bool lockstep) {
  runtime::PerceptionRuntimeConfig c;
  c.lcm_url = url();
  c.lockstep = lockstep;
  c.watermark_timeout_s = 2.0;
  return c;
}

double heightAt(const runtime::PerceptionRuntime& p, double x, double y) {
  const auto s = p.newestSnapshot();
  const long c = std::lround((x - s->origin_x) / s->resolution), r = std::lround((y - s->origin_y) / s->resolution);
  return s->known[s->index(static_cast<int>(r), static_cast<int>(c))] ? s->raw[s->index(static_cast<int>(r), static_cast<int>(c))] : NAN;
}

}  // namespace

TEST(PerceptionRuntime, LockstepReleaseWaitsForTheWatermarkAndFusesExactlyTheFramesUpToItsTime) {
  Fixture f(config(true));
  ASSERT_TRUE(f.pub.good());
  struct MapSpy {
    int n = 0;
    stride_lcm::height_map_t last;
    void on(const lcm::ReceiveBuffer*, const std::string&, const stride_lcm::height_map_t* m) {
      ++n;
      last = *m;
    }
  } spy;
  f.pub.subscribe(stride_lcm::channels::kHeightMap, &MapSpy::on, &spy);
  // The frame of t = 0.10 goes out late (after the release started waiting), then the state of
  // 0.10 that closes it; a frame of 0.20 is already there but belongs to the next release.
  const auto early = frame("front", 0.05, 0.0, 0.10, 0);
  f.pub.publish(stride_lcm::channels::kDepthFront, &early);
  const auto later = frame("rear", 0.20, 0.0, 0.30, 0);
  f.pub.publish(stride_lcm::channels::kDepthRear, &later);
  std::thread late([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    const auto m = frame("front", 0.10, 0.0, 0.12, 1);
    f.pub.publish(stride_lcm::channels::kDepthFront, &m);
    const auto s = state(0.10, 40);
    f.pub.publish(stride_lcm::channels::kState, &s);
  });
  const auto t0 = std::chrono::steady_clock::now();
  f.perception.release(0.10);
  const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  late.join();
  EXPECT_GT(waited, 0.25) << "the release waited for the state stream to reach its time";
  EXPECT_EQ(f.perception.framesFused(), 2) << "0.05 and 0.10 fused, 0.20 kept for later";
  EXPECT_NEAR(heightAt(f.perception, 0.2, 0.1), 0.12, 0.02) << "both fused in stamp order: the newer, higher one decides";
  const auto s2 = state(0.2, 80);
  f.pub.publish(stride_lcm::channels::kState, &s2);
  f.perception.release(0.2);
  EXPECT_EQ(f.perception.framesFused(), 3);
  EXPECT_NEAR(heightAt(f.perception, 0.2, 0.1), 0.30, 1e-4) << "a higher surface replaces the cell";
  // The MPC's view: the snapshot's terrain, with its age at use recorded.
  const auto terrain = f.perception.terrainForPlanner(0.25);
  ASSERT_TRUE(terrain);
  EXPECT_NEAR(terrain->height(0.0, 0.0), 0.30, 1e-3);
  EXPECT_NEAR(terrain->snapshot().map_time, 0.20, 1e-9);
  // The coarse telemetry map of each release on STRIDE_HEIGHT_MAP (10 cm cells, NaN = unknown).
  for (int k = 0; k < 20 && spy.n < 2; ++k) f.pub.handleTimeout(50);
  EXPECT_EQ(spy.n, 2);
  EXPECT_EQ(spy.last.seq, 1);
  EXPECT_EQ(spy.last.utime, 200000);
  EXPECT_NEAR(spy.last.resolution, 0.10, 1e-12);
  EXPECT_EQ(spy.last.rows, 40);
  f.perception.stop();
  const auto j = f.perception.summary({});
  EXPECT_EQ(j["perception_updates"], 2);
  EXPECT_NEAR(j["map_age_ms"]["max"].get<double>(), 50.0, 1e-6);
  EXPECT_EQ(j["watermark_timeouts"], 0);
  EXPECT_EQ(j["depth_frames_received"], 3);
}

TEST(PerceptionRuntime, DropoutKeepsTheMapAgesItAndIsCounted) {
  auto c = config(false);
  c.ignore_depth_from_s = 1.0;
  c.ignore_depth_for_s = 2.0;  // a fault window: frames of [1, 3) are discarded on receipt
  Fixture f(c);
  int64_t seq = 0;
  for (int k = 0; k < 24; ++k) {
    const auto m = frame("front", k / 6.0, 0.0, 0.05, seq++);
    f.pub.publish(stride_lcm::channels::kDepthFront, &m);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));  // a burst would overflow the socket
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // realtime: no watermark, let them arrive
  for (int k = 0; k <= 24; ++k) f.perception.release(k / 6.0 + 0.01);
  f.perception.stop();
  const auto j = f.perception.summary([](double, double) { return 0.05; });
  EXPECT_EQ(j["depth_frames_received"], 24);
  EXPECT_EQ(j["depth_frames_ignored_fault"], 12);
  EXPECT_EQ(j["dropouts"], 1);
  EXPECT_NEAR(j["longest_depth_gap_s"].get<double>(), 2.0 + 1.0 / 6.0, 0.02);
  EXPECT_LT(j["map_check"]["rmse_m"].get<double>(), 1e-4) << "the map was kept (and is right)";
  EXPECT_GT(j["map_check"]["cells"].get<int>(), 1000);
}

TEST(SceneTruth, HeightAndDistanceToTheNearestEdge) {
  scenario::Box step;
  step.center = {2.0, 0.0, 0.1};
  step.size = {2.0, 4.0, 0.2};
  const runtime::SceneTruth truth({step});
  EXPECT_DOUBLE_EQ(truth.height(0.5, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(truth.height(1.5, 0.0), 0.2);
  EXPECT_NEAR(truth.distanceToEdge(0.9, 0.0), 0.10, 1e-3);
  EXPECT_NEAR(truth.distanceToEdge(1.04, 0.3), 0.04, 1e-3);
  EXPECT_NEAR(truth.distanceToEdge(1.5, 1.95), 0.05, 1e-3) << "the side edge";
  EXPECT_DOUBLE_EQ(truth.distanceToEdge(0.2, 0.0), 0.2) << "capped at max_r";
  const runtime::SceneTruth flat({});
  EXPECT_DOUBLE_EQ(flat.distanceToEdge(0.0, 0.0, 0.3), 0.3);
}
