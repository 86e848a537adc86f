#include <stride/scenario/scenario.hpp>

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <set>
#include <sstream>

namespace stride::scenario {

namespace {

constexpr double kPi = 3.14159265358979323846;
double deg2rad(double d) { return d * kPi / 180.0; }

// Parsing context: where we are, for messages that name file, line and key.
struct Ctx {
  std::string source;

  [[noreturn]] void fail(const YAML::Node& node, const std::string& path, const std::string& msg) const {
    std::ostringstream os;
    os << "scenario " << source;
    if (node.IsDefined()) {
      const YAML::Mark mark = node.Mark();
      if (mark.line >= 0) os << ":" << mark.line + 1 << ":" << mark.column + 1;
    }
    os << ": '" << path << "': " << msg;
    throw ScenarioError(os.str());
  }

  void requireMap(const YAML::Node& node, const std::string& path) const {
    if (!node.IsMap()) fail(node, path, "must be a mapping {key: value, ...}");
  }

  // Unknown or duplicated keys are errors: a typo must not silently fall back to a default.
  void checkKeys(const YAML::Node& node, const std::string& path, std::initializer_list<const char*> allowed) const {
    requireMap(node, path);
    std::set<std::string> seen;
    for (const auto& kv : node) {
      const std::string key = kv.first.as<std::string>();
      const std::string where = path.empty() ? key : path + "." + key;
      bool ok = false;
      for (const char* a : allowed) ok = ok || key == a;
      if (!ok) {
        std::string list;
        for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
        fail(kv.first, where, "unknown key (allowed: " + list + ")");
      }
      if (!seen.insert(key).second) fail(kv.first, where, "duplicate key");
    }
  }

  static std::string join(const std::string& path, const char* key) {
    return path.empty() ? std::string(key) : path + "." + key;
  }

  double number(const YAML::Node& node, const std::string& path) const {
    if (!node.IsScalar()) fail(node, path, "must be a number");
    double v = 0.0;
    try {
      v = node.as<double>();
    } catch (const YAML::Exception&) {
      fail(node, path, "must be a number, got '" + node.Scalar() + "'");
    }
    if (!std::isfinite(v)) fail(node, path, "must be finite");
    return v;
  }

  double number(const YAML::Node& map, const std::string& path, const char* key, std::optional<double> dflt,
                double lo = -std::numeric_limits<double>::infinity(),
                double hi = std::numeric_limits<double>::infinity(), bool lo_open = false) const {
    const YAML::Node n = map[key];
    const std::string where = join(path, key);
    if (!n.IsDefined() || n.IsNull()) {
      if (!dflt) fail(map, where, "required key missing");
      return *dflt;
    }
    const double v = number(n, where);
    if (v < lo || v > hi || (lo_open && v == lo)) {
      std::ostringstream os;
      os << "value " << v << " out of range " << (lo_open ? "(" : "[") << lo << ", " << hi << "]";
      fail(n, where, os.str());
    }
    return v;
  }

  std::int64_t integer(const YAML::Node& map, const std::string& path, const char* key, std::optional<std::int64_t> dflt,
                       std::int64_t lo, std::int64_t hi) const {
    const YAML::Node n = map[key];
    const std::string where = join(path, key);
    if (!n.IsDefined() || n.IsNull()) {
      if (!dflt) fail(map, where, "required key missing");
      return *dflt;
    }
    if (!n.IsScalar()) fail(n, where, "must be an integer");
    std::int64_t v = 0;
    try {
      v = n.as<std::int64_t>();
    } catch (const YAML::Exception&) {
      fail(n, where, "must be an integer, got '" + n.Scalar() + "'");
    }
    if (v < lo || v > hi) fail(n, where, "value " + std::to_string(v) + " out of range");
    return v;
  }

  template <size_t N>
  std::array<double, N> vector(const YAML::Node& map, const std::string& path, const char* key,
                               std::optional<std::array<double, N>> dflt = std::nullopt) const {
    const YAML::Node n = map[key];
    const std::string where = join(path, key);
    if (!n.IsDefined() || n.IsNull()) {
      if (!dflt) fail(map, where, "required key missing");
      return *dflt;
    }
    if (!n.IsSequence() || n.size() != N) fail(n, where, "must be a list of " + std::to_string(N) + " numbers");
    std::array<double, N> out{};
    for (size_t i = 0; i < N; ++i) out[i] = number(n[i], where + "[" + std::to_string(i) + "]");
    return out;
  }

  // [lo, hi] with lo <= hi.
  std::array<double, 2> range(const YAML::Node& map, const std::string& path, const char* key) const {
    const auto r = vector<2>(map, path, key);
    if (r[0] > r[1]) fail(map[key], join(path, key), "range [lo, hi] needs lo <= hi");
    return r;
  }

  std::string string(const YAML::Node& map, const std::string& path, const char* key,
                     std::optional<std::string> dflt) const {
    const YAML::Node n = map[key];
    const std::string where = join(path, key);
    if (!n.IsDefined() || n.IsNull()) {
      if (!dflt) fail(map, where, "required key missing");
      return *dflt;
    }
    if (!n.IsScalar() || n.Scalar().empty()) fail(n, where, "must be a non-empty string");
    return n.Scalar();
  }

  Pose2 pose(const YAML::Node& n, const std::string& path, bool with_time, double* at_s = nullptr) const {
    if (with_time)
      checkKeys(n, path, {"x", "y", "yaw_deg", "at_s"});
    else
      checkKeys(n, path, {"x", "y", "yaw_deg"});
    Pose2 p;
    p.x = number(n, path, "x", std::nullopt);
    p.y = number(n, path, "y", std::nullopt);
    p.yaw_deg = number(n, path, "yaw_deg", 0.0, -360.0, 360.0);
    if (with_time) *at_s = number(n, path, "at_s", std::nullopt, 0.0);
    return p;
  }
};

void addBox(Scenario* s, int item, double cx, double cy, double cz, double sx, double sy, double sz, double yaw_deg) {
  Box b;
  b.center = {cx, cy, cz};
  b.size = {sx, sy, sz};
  b.yaw_deg = yaw_deg;
  b.item = item;
  s->boxes.push_back(b);
}

void parseBox(const Ctx& c, const YAML::Node& n, const std::string& path, int item, Scenario* s) {
  c.checkKeys(n, path, {"type", "center", "size", "yaw_deg"});
  const auto center = c.vector<3>(n, path, "center");
  const auto size = c.vector<3>(n, path, "size");
  for (int k = 0; k < 3; ++k)
    if (!(size[static_cast<size_t>(k)] > 0.0)) c.fail(n["size"], path + ".size", "extents must be positive");
  const double yaw = c.number(n, path, "yaw_deg", 0.0, -360.0, 360.0);
  addBox(s, item, center[0], center[1], center[2], size[0], size[1], size[2], yaw);
}

// Straight stairs up: step i (1..steps) is a solid from the ground to i * step_rise; the top
// step is extended by top_length (a landing), after which the ground follows again.
void parseStairs(const Ctx& c, const YAML::Node& n, const std::string& path, int item, Scenario* s) {
  c.checkKeys(n, path, {"type", "start", "yaw_deg", "step_run", "step_rise", "steps", "width", "top_length"});
  const auto start = c.vector<2>(n, path, "start");
  const double yaw = c.number(n, path, "yaw_deg", 0.0, -360.0, 360.0);
  const double run = c.number(n, path, "step_run", std::nullopt, 0.0, 10.0, true);
  const double rise = c.number(n, path, "step_rise", std::nullopt, 0.0, 1.0, true);
  const int steps = static_cast<int>(c.integer(n, path, "steps", std::nullopt, 1, 200));
  const double width = c.number(n, path, "width", std::nullopt, 0.0, 100.0, true);
  const double top = c.number(n, path, "top_length", 1.0, 0.0, 100.0);
  const double ux = std::cos(deg2rad(yaw)), uy = std::sin(deg2rad(yaw));
  for (int i = 1; i <= steps; ++i) {
    const double s0 = (i - 1) * run, s1 = i * run + (i == steps ? top : 0.0);
    const double mid = 0.5 * (s0 + s1), h = i * rise;
    addBox(s, item, start[0] + ux * mid, start[1] + uy * mid, 0.5 * h, s1 - s0, width, h, yaw);
    s->edges.push_back({start[0] + ux * s0, start[1] + uy * s0, yaw, (i - 1) * rise, h, item});
  }
  const double s_end = steps * run + top;
  s->edges.push_back({start[0] + ux * s_end, start[1] + uy * s_end, yaw, steps * rise, 0.0, item});
}

// The paper's stair-step distribution. Draw order per edge k (documented, part of the format):
// yaw_k ~ U(yaw_deg), dh_k ~ U(height), then the distance to the next edge ~ U(spacing).
// Edge 0 is at start_x. The level after edge k is level_{k-1} + dh_k, except that a change that
// would go below the ground goes up by the same amount instead (boxes cannot dig pits). The
// course ends at start_x + length (ground again). Edge k is the line through (x_k, y) turned
// by yaw_k from the lateral axis: x_edge_k(y') = x_k - (y' - y) tan(yaw_k). A point belongs to
// the last edge it is past. Boxes: the course is cut into lateral strips of strip_width, each
// step one axis-aligned box per strip (edges are staircased at strip resolution). landing
// (default 0) extends the last level that far past start_x + length before the ground: a place
// to stop on one level (the draws, hence the edges before it, stay those of the seed).
void parseSteppingCourse(const Ctx& c, const YAML::Node& n, const std::string& path, int item, Scenario* s) {
  c.checkKeys(n, path,
              {"type", "seed", "start_x", "y", "length", "width", "spacing", "height", "yaw_deg", "strip_width", "landing"});
  const std::uint64_t seed = static_cast<std::uint64_t>(c.integer(n, path, "seed", std::nullopt, 0,
                                                                  std::numeric_limits<std::int64_t>::max()));
  const double start_x = c.number(n, path, "start_x", std::nullopt);
  const double yc = c.number(n, path, "y", 0.0);
  const double length = c.number(n, path, "length", std::nullopt, 0.0, 1000.0, true);
  const double width = c.number(n, path, "width", std::nullopt, 0.0, 100.0, true);
  const auto spacing = c.range(n, path, "spacing");
  if (!(spacing[0] > 0.0)) c.fail(n["spacing"], path + ".spacing", "spacing must be positive");
  const auto height = c.range(n, path, "height");
  if (std::max(std::abs(height[0]), std::abs(height[1])) > 1.0)
    c.fail(n["height"], path + ".height", "height changes beyond 1 m are not a stepping course");
  const auto yaw = c.range(n, path, "yaw_deg");
  if (std::max(std::abs(yaw[0]), std::abs(yaw[1])) > 60.0)
    c.fail(n["yaw_deg"], path + ".yaw_deg", "edge yaw must stay within [-60, 60] deg");
  const double strip = c.number(n, path, "strip_width", 0.05, 0.005, 10.0);
  const double landing = c.number(n, path, "landing", 0.0, 0.0, 100.0);

  struct DrawnEdge {
    double x, tan_yaw, level;
  };
  std::vector<DrawnEdge> drawn;
  Rng rng(seed);
  double x = start_x, level = 0.0;
  const double end_x = start_x + length;
  while (x < end_x) {
    const double yaw_k = rng.uniform(yaw[0], yaw[1]);
    double dh = rng.uniform(height[0], height[1]);
    if (level + dh < 0.0) dh = -dh;
    const double before = level;
    level += dh;
    drawn.push_back({x, std::tan(deg2rad(yaw_k)), level});
    s->edges.push_back({x, yc, yaw_k, before, level, item});
    x += rng.uniform(spacing[0], spacing[1]);
  }
  const double ground_x = end_x + landing;
  s->edges.push_back({ground_x, yc, 0.0, level, 0.0, item});

  const int n_strips = std::max(1, static_cast<int>(std::ceil(width / strip - 1e-9)));
  const double strip_w = width / n_strips;
  for (int j = 0; j < n_strips; ++j) {
    const double y = yc - 0.5 * width + (j + 0.5) * strip_w;
    for (size_t k = 0; k < drawn.size(); ++k) {
      const double a = drawn[k].x - (y - yc) * drawn[k].tan_yaw;
      double b = ground_x;
      for (size_t m = k + 1; m < drawn.size(); ++m) b = std::min(b, drawn[m].x - (y - yc) * drawn[m].tan_yaw);
      const double lo = a, hi = std::min(b, ground_x);
      if (hi - lo < 1e-6 || drawn[k].level < 1e-6) continue;
      addBox(s, item, 0.5 * (lo + hi), y, 0.5 * drawn[k].level, hi - lo, strip_w, drawn[k].level, 0.0);
    }
  }
}

Scenario parseRoot(const Ctx& c, const YAML::Node& root) {
  if (!root.IsDefined() || root.IsNull()) c.fail(root, "", "empty scenario");
  c.checkKeys(root, "",
              {"name", "description", "duration_s", "gait", "mpc_hz", "start", "goal", "waypoints", "terrain", "pushes",
               "noise", "base_motion", "faults"});
  Scenario s;
  s.source = c.source;
  s.name = c.string(root, "", "name", std::nullopt);
  if (root["description"].IsDefined()) (void)c.string(root, "", "description", std::nullopt);
  s.duration_s = c.number(root, "", "duration_s", std::nullopt, 0.0, 1e6, true);
  {
    const std::string g = c.string(root, "", "gait", std::string("trot"));
    try {
      s.gait = parseGait(g);
    } catch (const ScenarioError&) {
      c.fail(root["gait"], "gait", "'" + g + "' is not one of stand, walk, trot, lmtr");
    }
  }
  if (root["mpc_hz"].IsDefined()) s.mpc_hz = c.number(root, "", "mpc_hz", std::nullopt, 0.0, 1000.0, true);
  if (root["start"].IsDefined()) s.start = c.pose(root["start"], "start", false);
  if (root["goal"].IsDefined() && root["waypoints"].IsDefined())
    c.fail(root["waypoints"], "waypoints", "give either goal or waypoints, not both");
  if (root["goal"].IsDefined()) s.goal = c.pose(root["goal"], "goal", false);
  if (root["waypoints"].IsDefined()) {
    const YAML::Node w = root["waypoints"];
    if (!w.IsSequence() || w.size() == 0) c.fail(w, "waypoints", "must be a non-empty list");
    for (size_t i = 0; i < w.size(); ++i) {
      const std::string path = "waypoints[" + std::to_string(i) + "]";
      Waypoint wp;
      wp.pose = c.pose(w[i], path, true, &wp.at_s);
      if (!s.waypoints.empty() && !(wp.at_s > s.waypoints.back().at_s))
        c.fail(w[i]["at_s"], path + ".at_s", "waypoint times must increase");
      s.waypoints.push_back(wp);
    }
  }
  if (root["terrain"].IsDefined()) {
    const YAML::Node t = root["terrain"];
    if (!t.IsSequence()) c.fail(t, "terrain", "must be a list of items");
    for (size_t i = 0; i < t.size(); ++i) {
      const std::string path = "terrain[" + std::to_string(i) + "]";
      c.requireMap(t[i], path);
      const std::string type = c.string(t[i], path, "type", std::nullopt);
      const int item = static_cast<int>(i);
      if (type == "box")
        parseBox(c, t[i], path, item, &s);
      else if (type == "stairs")
        parseStairs(c, t[i], path, item, &s);
      else if (type == "stepping_course")
        parseSteppingCourse(c, t[i], path, item, &s);
      else
        c.fail(t[i]["type"], path + ".type", "'" + type + "' is not one of box, stairs, stepping_course");
    }
  }
  if (root["pushes"].IsDefined()) {
    const YAML::Node p = root["pushes"];
    if (!p.IsSequence()) c.fail(p, "pushes", "must be a list");
    for (size_t i = 0; i < p.size(); ++i) {
      const std::string path = "pushes[" + std::to_string(i) + "]";
      c.checkKeys(p[i], path, {"at_s", "force_n", "duration_s"});
      Push push;
      push.at_s = c.number(p[i], path, "at_s", std::nullopt, 0.0);
      push.force_n = c.vector<3>(p[i], path, "force_n");
      push.duration_s = c.number(p[i], path, "duration_s", std::nullopt, 0.0, 1e6, true);
      s.pushes.push_back(push);
    }
  }
  if (root["noise"].IsDefined()) {
    const YAML::Node n = root["noise"];
    c.checkKeys(n, "noise", {"seed", "joint_pos_std", "joint_vel_std", "gyro_std", "acc_std", "imu_quat_std_deg"});
    Noise& z = s.noise;
    z.enabled = true;
    z.seed = static_cast<std::uint64_t>(c.integer(n, "noise", "seed", std::nullopt, 0,
                                                  std::numeric_limits<std::int64_t>::max()));
    z.joint_pos_std = c.number(n, "noise", "joint_pos_std", z.joint_pos_std, 0.0, 1.0);
    z.joint_vel_std = c.number(n, "noise", "joint_vel_std", z.joint_vel_std, 0.0, 100.0);
    z.gyro_std = c.number(n, "noise", "gyro_std", z.gyro_std, 0.0, 100.0);
    z.acc_std = c.number(n, "noise", "acc_std", z.acc_std, 0.0, 100.0);
    z.imu_quat_std_deg = c.number(n, "noise", "imu_quat_std_deg", z.imu_quat_std_deg, 0.0, 90.0);
  }
  if (root["base_motion"].IsDefined()) {
    const YAML::Node b = root["base_motion"];
    c.checkKeys(b, "base_motion",
                {"type", "lateral_m", "yaw_deg", "pitch_deg", "height_m", "freq_hz", "start_s", "duration_s"});
    BaseMotion& m = s.base_motion;
    const std::string type = c.string(b, "base_motion", "type", std::nullopt);
    if (type == "sway")
      m.type = BaseMotion::Type::Sway;
    else if (type == "none")
      m.type = BaseMotion::Type::None;
    else
      c.fail(b["type"], "base_motion.type", "'" + type + "' is not one of sway, none");
    m.lateral_m = c.number(b, "base_motion", "lateral_m", 0.0, -0.5, 0.5);
    m.yaw_deg = c.number(b, "base_motion", "yaw_deg", 0.0, -45.0, 45.0);
    m.pitch_deg = c.number(b, "base_motion", "pitch_deg", 0.0, -45.0, 45.0);
    m.height_m = c.number(b, "base_motion", "height_m", 0.0, -0.3, 0.3);
    m.freq_hz = c.number(b, "base_motion", "freq_hz", 0.5, 0.0, 20.0, true);
    m.start_s = c.number(b, "base_motion", "start_s", 0.0, 0.0);
    m.duration_s = c.number(b, "base_motion", "duration_s", 0.0, 0.0);
  }
  if (root["faults"].IsDefined()) {
    const YAML::Node f = root["faults"];
    c.checkKeys(f, "faults",
                {"seed", "state_drop", "command_delay_ms", "depth_dropouts", "terrain_offset_m", "solver_failures"});
    Faults& x = s.faults;
    x.enabled = true;
    x.seed = static_cast<std::uint64_t>(c.integer(f, "faults", "seed", static_cast<std::int64_t>(s.noise.seed), 0,
                                                  std::numeric_limits<std::int64_t>::max()));
    x.state_drop = c.number(f, "faults", "state_drop", 0.0, 0.0, 0.5);
    x.command_delay_ms = c.number(f, "faults", "command_delay_ms", 0.0, 0.0, 200.0);
    x.terrain_offset_m = c.number(f, "faults", "terrain_offset_m", 0.0, -0.3, 0.3);
    if (f["depth_dropouts"].IsDefined()) {
      const YAML::Node d = f["depth_dropouts"];
      if (!d.IsSequence()) c.fail(d, "faults.depth_dropouts", "must be a list of {start_s, duration_s}");
      for (size_t i = 0; i < d.size(); ++i) {
        const std::string path = "faults.depth_dropouts[" + std::to_string(i) + "]";
        c.checkKeys(d[i], path, {"start_s", "duration_s"});
        TimeWindow w;
        w.start_s = c.number(d[i], path, "start_s", std::nullopt, 0.0);
        w.duration_s = c.number(d[i], path, "duration_s", std::nullopt, 0.0, 1e6, true);
        x.depth_dropouts.push_back(w);
      }
    }
    if (f["solver_failures"].IsDefined()) {
      const YAML::Node d = f["solver_failures"];
      if (!d.IsSequence()) c.fail(d, "faults.solver_failures", "must be a list of {start_s, cycles}");
      for (size_t i = 0; i < d.size(); ++i) {
        const std::string path = "faults.solver_failures[" + std::to_string(i) + "]";
        c.checkKeys(d[i], path, {"start_s", "cycles"});
        SolverFailure sf;
        sf.start_s = c.number(d[i], path, "start_s", std::nullopt, 0.0);
        sf.cycles = static_cast<int>(c.integer(d[i], path, "cycles", std::nullopt, 1, 1000000));
        x.solver_failures.push_back(sf);
      }
    }
  }
  return s;
}

}  // namespace

const char* gaitName(Gait gait) {
  switch (gait) {
    case Gait::Stand: return "stand";
    case Gait::Walk: return "walk";
    case Gait::Trot: return "trot";
    case Gait::Lmtr: return "lmtr";
  }
  return "?";
}

Gait parseGait(const std::string& name) {
  if (name == "stand") return Gait::Stand;
  if (name == "walk") return Gait::Walk;
  if (name == "trot") return Gait::Trot;
  if (name == "lmtr") return Gait::Lmtr;
  throw ScenarioError("gait '" + name + "' is not one of stand, walk, trot, lmtr");
}

Scenario parseScenario(const std::string& yaml_text, const std::string& source_name) {
  const Ctx c{source_name};
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::ParserException& e) {
    throw ScenarioError("scenario " + source_name + ":" + std::to_string(e.mark.line + 1) + ":" +
                        std::to_string(e.mark.column + 1) + ": YAML syntax error: " + e.msg);
  }
  try {
    return parseRoot(c, root);
  } catch (const YAML::Exception& e) {  // anything yaml-cpp throws that the checks above missed
    throw ScenarioError("scenario " + source_name + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
}

Scenario loadScenarioFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ScenarioError("scenario " + path + ": cannot open the file");
  std::ostringstream text;
  text << in.rdbuf();
  return parseScenario(text.str(), path);
}

std::optional<Pose2> goalAt(const Scenario& s, double t) {
  if (s.goal) return s.goal;
  for (const Waypoint& w : s.waypoints)
    if (w.at_s >= t) return w.pose;
  if (!s.waypoints.empty()) return s.waypoints.back().pose;
  return std::nullopt;
}

std::optional<Pose2> finalGoal(const Scenario& s) {
  if (s.goal) return s.goal;
  if (!s.waypoints.empty()) return s.waypoints.back().pose;
  return std::nullopt;
}

double terrainHeight(const std::vector<Box>& boxes, double x, double y) {
  double h = 0.0;
  for (const Box& b : boxes) {
    const double yaw = deg2rad(b.yaw_deg);
    const double dx = x - b.center[0], dy = y - b.center[1];
    // Into the box frame.
    const double lx = std::cos(yaw) * dx + std::sin(yaw) * dy;
    const double ly = -std::sin(yaw) * dx + std::cos(yaw) * dy;
    constexpr double kEps = 1e-12;
    if (std::abs(lx) <= 0.5 * b.size[0] + kEps && std::abs(ly) <= 0.5 * b.size[1] + kEps)
      h = std::max(h, b.center[2] + 0.5 * b.size[2]);
  }
  return h;
}

Rng::Rng(std::uint64_t seed) : engine_(seed) {}
std::uint64_t Rng::next() { return engine_(); }
double Rng::uniform01() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
double Rng::uniform(double lo, double hi) { return lo + (hi - lo) * uniform01(); }
double Rng::normal() {
  // 1 - u in (0, 1]: log is finite.
  const double u1 = 1.0 - uniform01();
  const double u2 = uniform01();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
}

}  // namespace stride::scenario
