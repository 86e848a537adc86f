#pragma once
// A scenario file (DESIGN.md "scenario files", YAML) as a plain struct. Every terrain item is
// expanded to static boxes here, so the simulator's scene, the height query used by tests and
// the map-accuracy checks all see the same solids.
//
// Errors: ScenarioError, whose message names the file, the line:column yaml-cpp reports and
// the key path (e.g. "terrain[1].spacing"): an unknown key, a missing required key, a value of
// the wrong type, length or range.

#include <array>
#include <cstdint>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace stride::scenario {

class ScenarioError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class Gait { Stand, Walk, Trot, Lmtr };
const char* gaitName(Gait gait);
// "stand" | "walk" | "trot" | "lmtr"; throws ScenarioError otherwise.
Gait parseGait(const std::string& name);

struct Pose2 {
  double x = 0.0;        // m, world
  double y = 0.0;        // m
  double yaw_deg = 0.0;  // deg
};

struct Waypoint {
  Pose2 pose;
  double at_s = 0.0;  // sim time by which the pose should be reached
};

// A static solid standing on the ground: centre and full extents (m), yaw about z (deg).
struct Box {
  std::array<double, 3> center{0, 0, 0};
  std::array<double, 3> size{1, 1, 1};
  double yaw_deg = 0.0;
  int item = 0;  // index of the terrain item it came from
};

// A level change of a stairs or stepping course, for tests and terrain-feature checks.
struct Edge {
  double x = 0.0;          // m, where the edge crosses the item's centre line
  double y = 0.0;
  double yaw_deg = 0.0;    // edge direction relative to the item's lateral axis
  double height_before = 0.0;
  double height_after = 0.0;
  int item = 0;
};

struct Push {
  double at_s = 0.0;                       // sim time the force starts
  std::array<double, 3> force_n{0, 0, 0};  // N, world frame, at the base's centre of mass
  double duration_s = 0.0;
};

// Sensor noise: zero-mean Gaussian, standard deviations per channel. Present in the file ->
// enabled with these defaults unless a key overrides them.
struct Noise {
  bool enabled = false;
  std::uint64_t seed = 0;
  double joint_pos_std = 0.0005;  // rad
  double joint_vel_std = 0.01;    // rad/s
  double gyro_std = 0.002;        // rad/s
  double acc_std = 0.02;          // m/s^2
  double imu_quat_std_deg = 0.05; // deg, a small random rotation of the reported orientation
};

// A scripted base motion for the stand gait: lateral sway, yaw and height oscillations,
// sinusoids of one frequency starting at start_s (for duration_s, 0 = until the end).
struct BaseMotion {
  enum class Type { None, Sway };
  Type type = Type::None;
  double lateral_m = 0.0;  // amplitude
  double yaw_deg = 0.0;    // amplitude
  double pitch_deg = 0.0;  // amplitude
  double height_m = 0.0;   // amplitude
  double freq_hz = 0.5;
  double start_s = 0.0;
  double duration_s = 0.0;
};

// A window of sim time [start_s, start_s + duration_s).
struct TimeWindow {
  double start_s = 0.0;
  double duration_s = 0.0;
  bool contains(double t) const { return t >= start_s && t < start_s + duration_s; }
};

// Forced MPC solver failures: the `cycles` MPC cycles due at or after start_s fail (the runtime
// keeps the previous plan: the paper's fallback). Parsed here; applied by the MPC runtime.
struct SolverFailure {
  double start_s = 0.0;
  int cycles = 1;
};

// Fault injection (`faults:`). Sim side: state drops, command delay, depth dropouts, terrain
// offset; MPC side: solver failures. Absent keys inject nothing.
struct Faults {
  bool enabled = false;                     // a faults block is present
  std::uint64_t seed = 0;                   // draws of the state drops (default: noise.seed)
  double state_drop = 0.0;                  // fraction of robot_state_t not delivered [0, 0.5]
  double command_delay_ms = 0.0;            // a command takes effect this much later [0, 200]
  std::vector<TimeWindow> depth_dropouts;   // no depth frames in these windows of sim time
  double terrain_offset_m = 0.0;            // perceived terrain = true terrain + this (depth shifted)
  std::vector<SolverFailure> solver_failures;
};

struct Scenario {
  std::string source;  // file path or "<string>"
  std::string name;
  double duration_s = 0.0;
  Gait gait = Gait::Stand;
  std::optional<double> mpc_hz;
  Pose2 start;
  std::optional<Pose2> goal;        // either a goal ...
  std::vector<Waypoint> waypoints;  // ... or waypoints (or neither, e.g. stand)
  std::vector<Box> boxes;           // the expanded terrain
  std::vector<Edge> edges;          // level changes of stairs and stepping courses
  std::vector<Push> pushes;
  Noise noise;
  BaseMotion base_motion;
  Faults faults;
};

// The goal in force at sim time t: `goal` if given; with waypoints, the first one whose at_s is
// not yet past (at_s >= t), the last one after that; nullopt without either.
std::optional<Pose2> goalAt(const Scenario& s, double t);
// Where the scenario wants the robot in the end: `goal` or the last waypoint.
std::optional<Pose2> finalGoal(const Scenario& s);

Scenario loadScenarioFile(const std::string& path);
Scenario parseScenario(const std::string& yaml_text, const std::string& source_name = "<string>");

// True terrain height at (x, y): the highest box top whose footprint contains the point, or 0
// (the ground plane). Points on a box's boundary count as inside.
double terrainHeight(const std::vector<Box>& boxes, double x, double y);
inline double terrainHeight(const Scenario& s, double x, double y) { return terrainHeight(s.boxes, x, y); }

// The documented PRNG of stride's scenarios and simulator noise: std::mt19937_64 (its output
// sequence is fixed by the C++ standard) with explicit mappings, so a seed gives the same
// numbers with any standard library (std::uniform_real_distribution's is implementation-defined).
class Rng {
 public:
  explicit Rng(std::uint64_t seed);
  std::uint64_t next();
  double uniform01();                 // (r >> 11) * 2^-53, in [0, 1)
  double uniform(double lo, double hi);  // lo + (hi - lo) * uniform01()
  double normal();                    // Box-Muller on two uniform01() draws, no caching

 private:
  std::mt19937_64 engine_;
};

}  // namespace stride::scenario
