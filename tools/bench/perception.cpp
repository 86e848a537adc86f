// stride_bench perception [--cycles N] [--grid-m L] [--resolution R] [--seed S] [--png-prefix P] --json
// The perception thread's work per 6 Hz cycle, measured on real simulated depth: the robot walks
// through a seeded stepping course in MuJoCo (poses scripted at 0.3 m/s), front and rear depth
// frames are cast with mj_ray, and each cycle fuses both frames and processes the map (re-centre,
// ageing, hole fill, smoothing, slope cost, edges). Depth casting is the simulator's work and is
// not timed. Prints one JSON object per case.
#include "bench.hpp"

#include <stride/runtime/perception_pipeline.hpp>
#include <stride/runtime/timing_recorder.hpp>
#include <stride/scenario/scenario.hpp>
#include <stride/sim/depth_sensor.hpp>

#include <mujoco/mujoco.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <iostream>

namespace stride::bench {

namespace {
stride_lcm::depth_points_t toMessage(const sim::DepthFrame& f, const std::string& name, int64_t utime) {
  stride_lcm::depth_points_t m;
  m.utime = utime;
  m.seq = utime;
  m.sensor_name = name;
  for (int i = 0; i < 3; ++i) m.sensor_pos[i] = f.sensor_position[i];
  m.sensor_quat[0] = f.sensor_orientation.w();
  m.sensor_quat[1] = f.sensor_orientation.x();
  m.sensor_quat[2] = f.sensor_orientation.y();
  m.sensor_quat[3] = f.sensor_orientation.z();
  m.n_points = static_cast<int32_t>(f.points.size());
  m.points.reserve(f.points.size());
  for (const auto& p : f.points) m.points.push_back({p.x(), p.y(), p.z()});
  return m;
}
}  // namespace

int runPerception(int argc, char** argv) {
  int cycles = 60;
  double grid = 4.0, res = 0.02;
  uint64_t seed = 7;
  bool json = false;
  std::string png_prefix;
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
      return argv[++i];
    };
    try {
      if (a == "--cycles") cycles = std::stoi(next());
      else if (a == "--grid-m") grid = std::stod(next());
      else if (a == "--resolution") res = std::stod(next());
      else if (a == "--seed") seed = std::stoull(next());
      else if (a == "--json") json = true;
      else if (a == "--png-prefix") png_prefix = next();
      else {
        std::cerr << "stride_bench perception: unknown option '" << a << "'\n";
        return 2;
      }
    } catch (const std::exception& e) {
      std::cerr << "stride_bench perception: bad value for " << a << ": " << e.what() << "\n";
      return 2;
    }
  }
  if (!json) {
    std::cerr << "stride_bench perception: --json is required (the only output format)\n";
    return 2;
  }
  if (cycles < 2 || !(grid > 0.2) || !(res > 0.0)) {
    std::cerr << "stride_bench perception: need --cycles >= 2, --grid-m > 0.2, --resolution > 0\n";
    return 2;
  }
  const std::string yaml = "name: bench_perception\nduration_s: 30\ngait: stand\nstart: {x: 0.0, y: 0.0, yaw_deg: 0}\n"
                           "terrain:\n  - {type: stepping_course, seed: " + std::to_string(seed) +
                           ", start_x: 0.8, length: 6.0, width: 3.0, spacing: [0.25, 1.0], height: [-0.16, 0.16], "
                           "yaw_deg: [-15, 15]}\n";
  const scenario::Scenario sc = scenario::parseScenario(yaml);
  const robot::RobotDescription desc = robot::RobotDescription::fromUrdfFile(robot::RobotDescription::defaultUrdfPath());
  robot::MujocoBuildOptions opt;
  opt.ground_plane = true;
  for (const auto& b : sc.boxes) {
    robot::TerrainBox tb;
    tb.center = robot::Vec3(b.center[0], b.center[1], b.center[2]);
    tb.size = robot::Vec3(b.size[0], b.size[1], b.size[2]);
    tb.yaw = b.yaw_deg * M_PI / 180.0;
    opt.boxes.push_back(tb);
  }
  robot::MujocoModel model = robot::MujocoModel::build(desc, opt);
  robot::MjDataPtr data = model.makeData();
  sim::DepthSensor front(sim::frontDepthSensor(), seed), rear(sim::rearDepthSensor(), seed + 1);
  runtime::PerceptionConfig pc;
  pc.grid = elevation::GridSpec{grid, grid, res};
  runtime::PerceptionPipeline pipe(pc);
  sim::DepthFrame ff, fr;
  std::vector<double> fuse_ms, process_ms, total_ms;
  size_t features = 0;
  for (int k = 0; k < cycles; ++k) {
    const double t = k / 6.0, x = 0.3 * t;
    const double ground = scenario::terrainHeight(sc, x, 0.0);
    model.setBase(data.get(), robot::Vec3(x, 0.0, ground + desc.srbd().nominal_base_height), Eigen::Quaterniond::Identity());
    model.setJoints(data.get(), desc.nominalJoints());
    mj_forward(model.model(), data.get());
    front.capture(model.model(), data.get(), model.index(), &ff);
    rear.capture(model.model(), data.get(), model.index(), &fr);
    const auto mf = toMessage(ff, "front", static_cast<int64_t>(std::llround(t * 1e6)));
    const auto mr = toMessage(fr, "rear", static_cast<int64_t>(std::llround(t * 1e6)));
    const auto t0 = std::chrono::steady_clock::now();
    pipe.addFrame(mf, t);
    pipe.addFrame(mr, t);
    const auto t1 = std::chrono::steady_clock::now();
    const auto snap = pipe.update(t, x, 0.0, 0.0, ground);
    const auto t2 = std::chrono::steady_clock::now();
    features = snap->features.size();
    fuse_ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    process_ms.push_back(std::chrono::duration<double, std::milli>(t2 - t1).count());
    total_ms.push_back(std::chrono::duration<double, std::milli>(t2 - t0).count());
  }
  const auto d = runtime::Distribution::of(total_ms), df = runtime::Distribution::of(fuse_ms),
             dp = runtime::Distribution::of(process_ms);
  nlohmann::json j;
  j["name"] = "perception_update_" + std::to_string(static_cast<int>(std::lround(grid * 100))) + "cm_grid_" +
              std::to_string(static_cast<int>(std::lround(res * 1000))) + "mm";
  j["what"] = "per 6 Hz cycle: fuse a front and a rear depth frame and process the map into a terrain snapshot "
              "(recentre, age, CHOLMOD hole fill, smoothing, slope cost, edge features), walking a seeded stepping course";
  j["runs"] = cycles;
  j["median_ms"] = d.p50;
  j["p99_ms"] = d.p99;
  j["max_ms"] = d.max;
  j["fuse_median_ms"] = df.p50;
  j["process_median_ms"] = dp.p50;
  j["process_p99_ms"] = dp.p99;
  j["points_per_cycle"] = ff.points.size() + fr.points.size();
  j["cells"] = pipe.map().rows() * pipe.map().cols();
  const auto last = pipe.update(cycles / 6.0, 0.3 * (cycles - 1) / 6.0, 0, 0, 0);
  j["known_fraction_last"] = last->knownFraction();
  if (!png_prefix.empty()) j["images"] = runtime::writeSnapshotImages(*last, png_prefix);
  j["features_last"] = features;
  std::cout << j.dump() << std::endl;
  return 0;
}

}  // namespace stride::bench
