#include <stride/tools/task_file.hpp>

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

namespace stride::tools {

using planner::Vec2;
using planner::Vec3;

namespace {

constexpr double kDeg = M_PI / 180.0;
const char* kLegs[planner::kNumFeet] = {"LF", "RF", "LH", "RH"};

struct Ctx {
  std::string source;
  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw std::invalid_argument(source + ": " + key + ": " + what);
  }
  void keys(const YAML::Node& n, const std::string& where, const std::set<std::string>& allowed) const {
    if (!n.IsMap()) fail(where, "must be a map");
    for (const auto& kv : n) {
      const std::string k = kv.first.as<std::string>();
      if (!allowed.count(k)) fail(where.empty() ? k : where + "." + k, "unknown key");
    }
  }
  double num(const YAML::Node& n, const std::string& key) const {
    try {
      const double v = n.as<double>();
      if (!std::isfinite(v)) fail(key, "not a finite number");
      return v;
    } catch (const YAML::Exception&) {
      fail(key, "not a number");
    }
  }
  Vec3 vec3(const YAML::Node& n, const std::string& key) const {
    if (!n.IsSequence() || n.size() != 3) fail(key, "must be a list of 3 numbers");
    return Vec3(num(n[0], key), num(n[1], key), num(n[2], key));
  }
  Vec2 vec2(const YAML::Node& n, const std::string& key) const {
    if (!n.IsSequence() || n.size() != 2) fail(key, "must be a list of 2 numbers");
    return Vec2(num(n[0], key), num(n[1], key));
  }
};

}  // namespace

TaskFile parseTask(const std::string& text, const planner::PlannerModel& model, const std::string& source) {
  Ctx c{source};
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(source + ": parse error: " + e.what());
  }
  c.keys(root, "", {"name", "horizon_s", "max_iterations", "start", "base", "feet", "goal", "terrain", "gait"});
  TaskFile out;
  if (!root["name"]) c.fail("name", "required");
  out.name = root["name"].as<std::string>();

  // Terrain.
  std::vector<terrain::Box> boxes;
  if (root["terrain"]) {
    if (!root["terrain"].IsSequence()) c.fail("terrain", "must be a list");
    for (size_t i = 0; i < root["terrain"].size(); ++i) {
      const YAML::Node t = root["terrain"][i];
      const std::string k = "terrain[" + std::to_string(i) + "]";
      c.keys(t, k, {"type", "center", "size", "yaw_deg"});
      if (!t["type"] || t["type"].as<std::string>() != "box") c.fail(k + ".type", "only 'box' is supported here");
      terrain::Box b;
      if (!t["center"] || !t["size"]) c.fail(k, "box needs center and size");
      b.center = c.vec3(t["center"], k + ".center");
      b.size = c.vec3(t["size"], k + ".size");
      if ((b.size.array() <= 0).any()) c.fail(k + ".size", "must be > 0");
      b.yaw = t["yaw_deg"] ? c.num(t["yaw_deg"], k + ".yaw_deg") * kDeg : 0.0;
      boxes.push_back(b);
    }
  }
  terrain::TerrainPtr ter;
  if (boxes.empty())
    ter = std::make_shared<terrain::FlatTerrain>(0.0);
  else
    ter = std::make_shared<terrain::BoxTerrain>(0.0, boxes);

  double sx = 0, sy = 0, syaw = 0;
  if (root["start"]) {
    const YAML::Node s = root["start"];
    c.keys(s, "start", {"x", "y", "yaw_deg"});
    if (s["x"]) sx = c.num(s["x"], "start.x");
    if (s["y"]) sy = c.num(s["y"], "start.y");
    if (s["yaw_deg"]) syaw = c.num(s["yaw_deg"], "start.yaw_deg") * kDeg;
  }
  planner::Task task = planner::standingTask(model, ter, sx, sy, syaw);
  if (root["horizon_s"]) task.horizon = c.num(root["horizon_s"], "horizon_s");
  if (root["max_iterations"]) {
    const double v = c.num(root["max_iterations"], "max_iterations");
    if (v < 0 || v != std::floor(v)) c.fail("max_iterations", "must be an integer >= 0");
    out.max_iterations = static_cast<int>(v);
  }
  if (root["base"]) {
    const YAML::Node b = root["base"];
    c.keys(b, "base", {"position", "euler_deg", "linear_velocity", "angular_velocity"});
    if (b["position"]) task.start.position = c.vec3(b["position"], "base.position");
    if (b["euler_deg"]) task.start.euler = c.vec3(b["euler_deg"], "base.euler_deg") * kDeg;
    if (b["linear_velocity"]) task.start.linear_velocity = c.vec3(b["linear_velocity"], "base.linear_velocity");
    if (b["angular_velocity"]) task.start.angular_velocity = c.vec3(b["angular_velocity"], "base.angular_velocity");
  }
  if (root["feet"]) {
    const YAML::Node f = root["feet"];
    c.keys(f, "feet", {"LF", "RF", "LH", "RH"});
    for (int i = 0; i < planner::kNumFeet; ++i) {
      if (!f[kLegs[i]]) continue;
      const YAML::Node n = f[kLegs[i]];
      const std::string k = std::string("feet.") + kLegs[i];
      c.keys(n, k, {"phase", "time_in_phase", "swing_duration", "position", "velocity", "touchdown_xy"});
      planner::FootState& fs = task.feet[i];
      if (n["phase"]) {
        const std::string p = n["phase"].as<std::string>();
        if (p == "stance") fs.phase = planner::FootPhase::kStance;
        else if (p == "swing") fs.phase = planner::FootPhase::kSwing;
        else c.fail(k + ".phase", "must be stance or swing");
      }
      if (n["time_in_phase"]) fs.time_in_phase = c.num(n["time_in_phase"], k + ".time_in_phase");
      if (n["swing_duration"]) fs.swing_duration = c.num(n["swing_duration"], k + ".swing_duration");
      if (n["position"]) fs.position = c.vec3(n["position"], k + ".position");
      if (n["velocity"]) fs.velocity = c.vec3(n["velocity"], k + ".velocity");
      fs.touchdown_xy = n["touchdown_xy"] ? c.vec2(n["touchdown_xy"], k + ".touchdown_xy")
                                          : Vec2(fs.position.x(), fs.position.y());
    }
  }
  if (!root["goal"]) c.fail("goal", "required");
  {
    const YAML::Node g = root["goal"];
    c.keys(g, "goal", {"x", "y", "yaw_deg", "stop"});
    task.goal.x = g["x"] ? c.num(g["x"], "goal.x") : sx;
    task.goal.y = g["y"] ? c.num(g["y"], "goal.y") : sy;
    task.goal.yaw = g["yaw_deg"] ? c.num(g["yaw_deg"], "goal.yaw_deg") * kDeg : syaw;
    if (g["stop"]) task.goal.stop = g["stop"].as<bool>();
  }
  if (root["gait"]) {
    const YAML::Node g = root["gait"];
    c.keys(g, "gait", {"duty_factor", "cycle_factor", "offsets", "swing_height"});
    if (g["duty_factor"]) task.gait.duty_factor = c.num(g["duty_factor"], "gait.duty_factor");
    if (g["cycle_factor"]) task.gait.cycle_factor = c.num(g["cycle_factor"], "gait.cycle_factor");
    if (g["swing_height"]) task.gait.swing_height = c.num(g["swing_height"], "gait.swing_height");
    if (g["offsets"]) {
      if (!g["offsets"].IsSequence() || g["offsets"].size() != 4) c.fail("gait.offsets", "must be a list of 4 numbers");
      for (int i = 0; i < 4; ++i) task.gait.offsets[i] = c.num(g["offsets"][i], "gait.offsets");
    }
    if (!(task.gait.duty_factor > 0 && task.gait.duty_factor < 1)) c.fail("gait.duty_factor", "must be in (0, 1)");
    if (!(task.gait.cycle_factor >= 0 && task.gait.cycle_factor < 1)) c.fail("gait.cycle_factor", "must be in [0, 1)");
  }
  out.task = task;
  return out;
}

TaskFile loadTaskFile(const std::string& path, const planner::PlannerModel& model) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument(path + ": cannot open");
  std::stringstream ss;
  ss << in.rdbuf();
  return parseTask(ss.str(), model, path);
}

}  // namespace stride::tools

