// stride_scenario: the shipped files parse, terrain expansion and height queries, the
// stepping course's determinism and documented PRNG, and one test per error class.
#include <stride/scenario/scenario.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>

using namespace stride::scenario;

namespace {

std::string scenarioPath(const std::string& name) { return std::string(STRIDE_SOURCE_DIR) + "/scenarios/" + name; }

// Expects a ScenarioError whose message contains every fragment.
void expectError(const std::string& yaml, std::initializer_list<const char*> fragments) {
  try {
    parseScenario(yaml, "test.yaml");
    ADD_FAILURE() << "no error for:\n" << yaml;
  } catch (const ScenarioError& e) {
    const std::string msg = e.what();
    for (const char* f : fragments) EXPECT_NE(msg.find(f), std::string::npos) << "'" << f << "' not in: " << msg;
  }
}

const char* kMinimal = "name: t\nduration_s: 5\n";

}  // namespace

TEST(Scenario, EveryShippedFileParses) {
  int n = 0;
  for (const auto& entry : std::filesystem::directory_iterator(std::string(STRIDE_SOURCE_DIR) + "/scenarios")) {
    if (entry.path().extension() != ".yaml") continue;
    const Scenario s = loadScenarioFile(entry.path().string());
    EXPECT_EQ(s.name, entry.path().stem().string()) << "name should match the file name";
    EXPECT_GT(s.duration_s, 0.0);
    ++n;
  }
  EXPECT_GE(n, 7);
}

TEST(Scenario, FieldsOfTheDesignExample) {
  const Scenario s = loadScenarioFile(scenarioPath("step_up_0.20.yaml"));
  EXPECT_EQ(s.name, "step_up_0.20");
  EXPECT_DOUBLE_EQ(s.duration_s, 30.0);
  EXPECT_EQ(s.gait, Gait::Trot);
  ASSERT_TRUE(s.mpc_hz.has_value());
  EXPECT_DOUBLE_EQ(*s.mpc_hz, 10.0);
  ASSERT_TRUE(s.goal.has_value());
  EXPECT_DOUBLE_EQ(s.goal->x, 3.0);
  ASSERT_EQ(s.boxes.size(), 1u);
  EXPECT_DOUBLE_EQ(terrainHeight(s, 0.5, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(terrainHeight(s, 1.5, 1.9), 0.2);
  EXPECT_DOUBLE_EQ(terrainHeight(s, 1.5, 2.1), 0.0);
  EXPECT_FALSE(s.noise.enabled);

  const Scenario p = loadScenarioFile(scenarioPath("stand_push.yaml"));
  EXPECT_EQ(p.gait, Gait::Stand);
  ASSERT_EQ(p.pushes.size(), 2u);
  EXPECT_DOUBLE_EQ(p.pushes[0].force_n[1], 100.0);
  EXPECT_DOUBLE_EQ(p.pushes[0].duration_s, 0.2);
  EXPECT_TRUE(p.noise.enabled);
  EXPECT_EQ(p.noise.seed, 1u);

  const Scenario w = loadScenarioFile(scenarioPath("stand_sway.yaml"));
  EXPECT_EQ(w.base_motion.type, BaseMotion::Type::Sway);
  EXPECT_DOUBLE_EQ(w.base_motion.lateral_m, 0.05);
  EXPECT_DOUBLE_EQ(w.base_motion.yaw_deg, 10.0);
  EXPECT_DOUBLE_EQ(w.base_motion.start_s, 3.0);

  const Scenario wp = loadScenarioFile(scenarioPath("flat_waypoints.yaml"));
  ASSERT_EQ(wp.waypoints.size(), 3u);
  EXPECT_DOUBLE_EQ(wp.waypoints[2].pose.yaw_deg, 90.0);
  EXPECT_DOUBLE_EQ(wp.waypoints[2].at_s, 20.0);
  EXPECT_FALSE(wp.goal.has_value());
}

TEST(Scenario, GoalInForceOverTime) {
  const Scenario wp = loadScenarioFile(scenarioPath("flat_waypoints.yaml"));
  EXPECT_DOUBLE_EQ(goalAt(wp, 0.0)->x, 1.5);
  EXPECT_DOUBLE_EQ(goalAt(wp, 6.0)->y, 0.0);   // at_s itself still counts for that waypoint
  EXPECT_DOUBLE_EQ(goalAt(wp, 6.01)->y, 1.0);
  EXPECT_DOUBLE_EQ(goalAt(wp, 19.0)->yaw_deg, 90.0);
  EXPECT_DOUBLE_EQ(goalAt(wp, 100.0)->x, 2.5);
  EXPECT_DOUBLE_EQ(finalGoal(wp)->x, 2.5);
  const Scenario g = loadScenarioFile(scenarioPath("flat_goal_3m.yaml"));
  EXPECT_DOUBLE_EQ(goalAt(g, 7.0)->x, 3.0);
  EXPECT_DOUBLE_EQ(finalGoal(g)->x, 3.0);
  const Scenario none = loadScenarioFile(scenarioPath("stand.yaml"));
  EXPECT_FALSE(goalAt(none, 1.0).has_value());
  EXPECT_FALSE(finalGoal(none).has_value());
}

TEST(Scenario, YawedBoxHeightQuery) {
  const Scenario s = parseScenario(std::string(kMinimal) +
                                   "terrain:\n  - {type: box, center: [0, 0, 0.05], size: [2.0, 0.2, 0.1], yaw_deg: 90}\n"
                                   "  - {type: box, center: [0, 0, 0.5], size: [0.1, 0.1, 0.2]}\n");
  EXPECT_NEAR(terrainHeight(s, 0.0, 0.9), 0.1, 1e-12);   // long axis now along y
  EXPECT_NEAR(terrainHeight(s, 0.9, 0.0), 0.0, 1e-12);
  EXPECT_NEAR(terrainHeight(s, 0.0, 0.0), 0.6, 1e-12);   // highest top wins
}

TEST(Scenario, StairsExpandToSolidSteps) {
  const Scenario s = loadScenarioFile(scenarioPath("stairs.yaml"));
  ASSERT_EQ(s.boxes.size(), 5u);
  for (int i = 0; i < 5; ++i) {
    const double x = 1.0 + 0.3 * i + 0.15;
    EXPECT_NEAR(terrainHeight(s, x, 0.0), 0.1 * (i + 1), 1e-12) << i;
    EXPECT_NEAR(terrainHeight(s, x, 0.99), 0.1 * (i + 1), 1e-12) << i;
    EXPECT_NEAR(terrainHeight(s, x, 1.01), 0.0, 1e-12) << i;
  }
  EXPECT_NEAR(terrainHeight(s, 1.0 + 1.5 + 1.4, 0.0), 0.5, 1e-12);  // landing
  EXPECT_NEAR(terrainHeight(s, 1.0 + 1.5 + 1.6, 0.0), 0.0, 1e-12);
  EXPECT_NEAR(terrainHeight(s, 0.99, 0.0), 0.0, 1e-12);
  ASSERT_EQ(s.edges.size(), 6u);
  EXPECT_NEAR(s.edges[2].x, 1.6, 1e-12);
  EXPECT_NEAR(s.edges[2].height_after - s.edges[2].height_before, 0.1, 1e-12);
}

TEST(Scenario, RngIsTheDocumentedMt19937_64Mapping) {
  // The standard fixes mt19937_64's 10000th output for the default seed.
  Rng def(5489u);
  std::uint64_t v = 0;
  for (int i = 0; i < 10000; ++i) v = def.next();
  EXPECT_EQ(v, 9981545732273789042ull);
  Rng a(7);
  std::mt19937_64 ref(7);
  for (int i = 0; i < 100; ++i) {
    const double expected = -2.0 + 5.0 * (static_cast<double>(ref() >> 11) * 0x1.0p-53);
    EXPECT_EQ(a.uniform(-2.0, 3.0), expected);
  }
  Rng n(11);
  double sum = 0, sum2 = 0;
  for (int i = 0; i < 20000; ++i) {
    const double x = n.normal();
    ASSERT_TRUE(std::isfinite(x));
    sum += x;
    sum2 += x * x;
  }
  EXPECT_NEAR(sum / 20000, 0.0, 0.03);
  EXPECT_NEAR(sum2 / 20000, 1.0, 0.05);
}

TEST(Scenario, SteppingCourseFollowsTheDistributionAndDrawOrder) {
  const Scenario s = loadScenarioFile(scenarioPath("stepping_course.yaml"));
  ASSERT_GE(s.edges.size(), 4u);
  // Draw order: yaw, height change, spacing; the first edge at start_x.
  std::mt19937_64 ref(7);
  auto u = [&](double lo, double hi) { return lo + (hi - lo) * (static_cast<double>(ref() >> 11) * 0x1.0p-53); };
  const double yaw0 = u(-15, 15), dh0 = u(-0.16, 0.16), gap0 = u(0.25, 1.0);
  EXPECT_DOUBLE_EQ(s.edges[0].x, 1.0);
  EXPECT_DOUBLE_EQ(s.edges[0].yaw_deg, yaw0);
  EXPECT_DOUBLE_EQ(s.edges[0].height_after, std::abs(dh0));  // from the ground a drop is reflected up
  EXPECT_DOUBLE_EQ(s.edges[1].x, 1.0 + gap0);
  for (size_t k = 0; k + 1 < s.edges.size(); ++k) {
    const Edge& e = s.edges[k];
    EXPECT_GE(e.height_after, 0.0);
    EXPECT_LE(std::abs(e.height_after - e.height_before), 0.16 + 1e-12);
    EXPECT_LE(std::abs(e.yaw_deg), 15.0);
    if (k + 2 < s.edges.size()) {
      const double gap = s.edges[k + 1].x - e.x;
      EXPECT_GE(gap, 0.25);
      EXPECT_LE(gap, 1.0);
    }
    // On the centre line, half-way to the next edge, the terrain is at this edge's level.
    const double mid = 0.5 * (e.x + s.edges[k + 1].x);
    EXPECT_NEAR(terrainHeight(s, mid, 0.0), e.height_after, 1e-9) << "edge " << k;
  }
  EXPECT_DOUBLE_EQ(s.edges.back().x, 7.0);
  EXPECT_DOUBLE_EQ(s.edges.back().height_after, 0.0);
  EXPECT_NEAR(terrainHeight(s, 7.01, 0.0), 0.0, 1e-12);
  EXPECT_NEAR(terrainHeight(s, 3.0, 1.6), 0.0, 1e-12);  // outside the 3 m width
  // A yawed edge: at the strip centres either side of the edge line the level differs by the step.
  const Edge& e1 = s.edges[1];
  const double y = 0.925;  // a strip centre (3.0 m / 0.05 m strips)
  const double x_line = e1.x - y * std::tan(e1.yaw_deg * M_PI / 180.0);
  EXPECT_NEAR(terrainHeight(s, x_line - 0.02, y), e1.height_before, 1e-9);
  EXPECT_NEAR(terrainHeight(s, x_line + 0.02, y), e1.height_after, 1e-9);
}

TEST(Scenario, SteppingCourseIsTheSameForTheSameSeed) {
  const std::string base = std::string(kMinimal) +
                           "terrain:\n  - {type: stepping_course, seed: SEED, start_x: 1.0, length: 6.0, width: 3.0,"
                           " spacing: [0.25, 1.0], height: [-0.16, 0.16], yaw_deg: [-15, 15]}\n";
  auto withSeed = [&](const char* seed) {
    std::string y = base;
    y.replace(y.find("SEED"), 4, seed);
    return parseScenario(y);
  };
  const Scenario a = withSeed("7"), b = withSeed("7"), c = withSeed("8");
  ASSERT_EQ(a.boxes.size(), b.boxes.size());
  ASSERT_GT(a.boxes.size(), 10u);
  // Field by field: Box has padding after `item`, which memcmp would compare as garbage.
  for (size_t i = 0; i < a.boxes.size(); ++i) {
    EXPECT_EQ(a.boxes[i].center, b.boxes[i].center) << "box " << i;
    EXPECT_EQ(a.boxes[i].size, b.boxes[i].size) << "box " << i;
    EXPECT_EQ(a.boxes[i].yaw_deg, b.boxes[i].yaw_deg) << "box " << i;
    EXPECT_EQ(a.boxes[i].item, b.boxes[i].item) << "box " << i;
  }
  bool differs = c.boxes.size() != a.boxes.size();
  for (size_t i = 0; !differs && i < a.boxes.size(); ++i) differs = a.boxes[i].center != c.boxes[i].center;
  EXPECT_TRUE(differs);
}

// landing extends the last level before the ground; the edges drawn before it stay the seed's.
TEST(Scenario, SteppingCourseLandingExtendsTheLastLevel) {
  const std::string base = std::string(kMinimal) +
                           "terrain:\n  - {type: stepping_course, seed: 3, start_x: 1.0, length: 3.0, width: 2.0,"
                           " spacing: [0.25, 1.0], height: [-0.16, 0.16], yaw_deg: [-15, 15]LANDING}\n";
  auto with = [&](const std::string& landing) {
    std::string y = base;
    y.replace(y.find("LANDING"), 7, landing);
    return parseScenario(y);
  };
  const Scenario plain = with(""), landed = with(", landing: 1.5");
  ASSERT_EQ(plain.edges.size(), landed.edges.size());
  for (size_t k = 0; k + 1 < plain.edges.size(); ++k) {
    EXPECT_EQ(plain.edges[k].x, landed.edges[k].x) << "edge " << k;
    EXPECT_EQ(plain.edges[k].height_after, landed.edges[k].height_after) << "edge " << k;
  }
  const double last = plain.edges[plain.edges.size() - 2].height_after;
  ASSERT_GT(last, 0.0);
  EXPECT_DOUBLE_EQ(plain.edges.back().x, 4.0);
  EXPECT_DOUBLE_EQ(landed.edges.back().x, 5.5);
  EXPECT_DOUBLE_EQ(landed.edges.back().height_before, last);
  EXPECT_NEAR(terrainHeight(plain, 4.5, 0.0), 0.0, 1e-12);
  EXPECT_NEAR(terrainHeight(landed, 4.5, 0.0), last, 1e-9);
  EXPECT_NEAR(terrainHeight(landed, 5.45, 0.9), last, 1e-9);
  EXPECT_NEAR(terrainHeight(landed, 5.55, 0.0), 0.0, 1e-12);
  expectError(base.substr(0, base.find("LANDING")) + ", landing: -1}\n", {"landing"});
}

TEST(ScenarioErrors, UnknownKeysNameTheKeyAndLine) {
  expectError(std::string(kMinimal) + "colour: red\n", {"test.yaml:3:", "'colour'", "unknown key"});
  expectError(std::string(kMinimal) + "terrain:\n  - {type: box, center: [0,0,0], size: [1,1,1], colour: 3}\n",
              {"test.yaml:4:", "terrain[0].colour", "unknown key"});
  expectError(std::string(kMinimal) + "noise: {seed: 1, sigma: 2}\n", {"noise.sigma"});
  expectError(std::string(kMinimal) + "start: {x: 0, y: 0, z: 1}\n", {"start.z"});
  expectError(std::string(kMinimal) + "duration_s: 6\n", {"duration_s", "duplicate"});
}

TEST(ScenarioErrors, MissingRequiredKeys) {
  expectError("duration_s: 5\n", {"'name'", "required"});
  expectError("name: t\n", {"'duration_s'", "required"});
  expectError(std::string(kMinimal) + "terrain:\n  - {type: box, center: [0,0,0]}\n", {"terrain[0].size", "required"});
  expectError(std::string(kMinimal) + "pushes: [{at_s: 1, force_n: [0, 1, 0]}]\n", {"pushes[0].duration_s"});
  expectError(std::string(kMinimal) + "goal: {y: 1}\n", {"goal.x"});
}

TEST(ScenarioErrors, BadValues) {
  expectError("name: t\nduration_s: abc\n", {"test.yaml:2:", "'duration_s'", "number", "abc"});
  expectError("name: t\nduration_s: -1\n", {"'duration_s'", "out of range"});
  expectError(std::string(kMinimal) + "gait: gallop\n", {"'gait'", "gallop"});
  expectError(std::string(kMinimal) + "mpc_hz: 0\n", {"'mpc_hz'"});
  expectError(std::string(kMinimal) + "terrain:\n  - {type: ramp}\n", {"terrain[0].type", "ramp"});
  expectError(std::string(kMinimal) + "terrain:\n  - {type: box, center: [0,0], size: [1,1,1]}\n",
              {"terrain[0].center", "3 numbers"});
  expectError(std::string(kMinimal) + "terrain:\n  - {type: box, center: [0,0,0], size: [1,0,1]}\n",
              {"terrain[0].size", "positive"});
  expectError(std::string(kMinimal) +
                  "terrain:\n  - {type: stepping_course, seed: 1, start_x: 0, length: 2, width: 1,"
                  " spacing: [1.0, 0.5], height: [0, 0.1], yaw_deg: [0, 0]}\n",
              {"terrain[0].spacing", "lo <= hi"});
  expectError(std::string(kMinimal) + "terrain:\n  - {type: stairs, start: [0, 0], step_run: 0.3, step_rise: 0.1,"
                                      " steps: 2.5, width: 1}\n",
              {"terrain[0].steps", "integer"});
  expectError(std::string(kMinimal) + "terrain: {type: box}\n", {"'terrain'", "list"});
  expectError(std::string(kMinimal) + "base_motion: {type: dance}\n", {"base_motion.type", "dance"});
  expectError(std::string(kMinimal) + "noise: {seed: -3}\n", {"noise.seed"});
  expectError(std::string(kMinimal) + "goal: {x: 1, y: 0}\nwaypoints: [{x: 1, y: 0, at_s: 1}]\n",
              {"waypoints", "not both"});
  expectError(std::string(kMinimal) + "waypoints: [{x: 1, y: 0, at_s: 2}, {x: 2, y: 0, at_s: 1}]\n",
              {"waypoints[1].at_s", "increase"});
  expectError(std::string(kMinimal) + "duration_s2: .nan\n", {"duration_s2"});
  expectError("name: t\nduration_s: .inf\n", {"'duration_s'", "finite"});
}

TEST(ScenarioErrors, SyntaxAndFileErrors) {
  expectError("name: t\nduration_s: [1, 2\n", {"test.yaml:", "YAML syntax error"});
  expectError("", {"empty scenario"});
  expectError("- 1\n- 2\n", {"mapping"});
  try {
    loadScenarioFile("/nonexistent/x.yaml");
    ADD_FAILURE();
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/x.yaml"), std::string::npos);
  }
}

TEST(ScenarioFaults, TheFaultsBlockParses) {
  const Scenario none = parseScenario(kMinimal);
  EXPECT_FALSE(none.faults.enabled);
  EXPECT_EQ(none.faults.state_drop, 0.0);
  const Scenario s = parseScenario(std::string(kMinimal) +
                                   "noise: {seed: 9}\n"
                                   "faults:\n"
                                   "  state_drop: 0.05\n"
                                   "  command_delay_ms: 20\n"
                                   "  depth_dropouts: [{start_s: 4.0, duration_s: 2.0}, {start_s: 9, duration_s: 0.5}]\n"
                                   "  terrain_offset_m: -0.05\n"
                                   "  solver_failures: [{start_s: 6.0, cycles: 3}]\n");
  const Faults& f = s.faults;
  EXPECT_TRUE(f.enabled);
  EXPECT_EQ(f.seed, 9u) << "the noise seed by default";
  EXPECT_DOUBLE_EQ(f.state_drop, 0.05);
  EXPECT_DOUBLE_EQ(f.command_delay_ms, 20.0);
  ASSERT_EQ(f.depth_dropouts.size(), 2u);
  EXPECT_DOUBLE_EQ(f.depth_dropouts[0].start_s, 4.0);
  EXPECT_TRUE(f.depth_dropouts[0].contains(5.99));
  EXPECT_FALSE(f.depth_dropouts[0].contains(6.0));
  EXPECT_FALSE(f.depth_dropouts[0].contains(3.99));
  EXPECT_DOUBLE_EQ(f.terrain_offset_m, -0.05);
  ASSERT_EQ(f.solver_failures.size(), 1u);
  EXPECT_DOUBLE_EQ(f.solver_failures[0].start_s, 6.0);
  EXPECT_EQ(f.solver_failures[0].cycles, 3);
  EXPECT_EQ(parseScenario(std::string(kMinimal) + "faults: {seed: 4, state_drop: 0.1}\n").faults.seed, 4u);
}

TEST(ScenarioFaults, BadFaultsNameTheKey) {
  expectError(std::string(kMinimal) + "faults: {drops: 0.1}\n", {"faults.drops", "unknown key"});
  expectError(std::string(kMinimal) + "faults: {state_drop: 0.9}\n", {"faults.state_drop", "out of range"});
  expectError(std::string(kMinimal) + "faults: {command_delay_ms: -1}\n", {"faults.command_delay_ms"});
  expectError(std::string(kMinimal) + "faults: {terrain_offset_m: 1.0}\n", {"faults.terrain_offset_m"});
  expectError(std::string(kMinimal) + "faults: {depth_dropouts: [{start_s: 1}]}\n",
              {"faults.depth_dropouts[0].duration_s", "required"});
  expectError(std::string(kMinimal) + "faults: {depth_dropouts: {start_s: 1}}\n", {"faults.depth_dropouts", "list"});
  expectError(std::string(kMinimal) + "faults: {solver_failures: [{start_s: 1, cycles: 0}]}\n",
              {"faults.solver_failures[0].cycles", "out of range"});
  expectError(std::string(kMinimal) + "faults: {solver_failures: [{start_s: 1, cycles: 2.5}]}\n",
              {"faults.solver_failures[0].cycles", "integer"});
}
