// Perceptive locomotion in the loop (paper Sec. III-E, IV-B.a): stride_sim publishes depth at
// 6 Hz, stride_onboard's perception thread maps it and the heuristic MPC plans its trot on that
// map, not on the scene's boxes. stride_sim and stride_onboard run here as two processes in
// lockstep (not through stride_sil: the dropout test passes an onboard flag stride_sil does not
// forward). Every run prints the figures the issue asks for: the footholds' distance to the true
// edges (executed stance feet, and the planned touchdowns), the map RMSE on measured cells
// against the true heights, perception timing and map age.
#include <stride/runtime/scene_truth.hpp>
#include <stride/scenario/scenario.hpp>

#include "sil_run.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

std::string bin(const std::string& name) { return std::string(STRIDE_BINARY_DIR) + "/bin/" + name; }
std::string scenarioPath(const std::string& name) { return std::string(STRIDE_SOURCE_DIR) + "/scenarios/" + name; }

std::string lastJsonLine(const std::string& path) {
  std::ifstream in(path);
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty() && line[0] == '{') last = line;
  return last;
}

struct PairRun {
  int rc = -1;
  nlohmann::json sim, onboard;
  std::string dir, log;
  bool ok() const { return rc == 0 && sim.is_object() && onboard.is_object(); }
};

// Both processes on a private loopback when this process may make one (root), else as is
// (tools/test.sh already made one); a port of this test process's own.
PairRun runPair(const std::string& scenario, double duration, const std::string& onboard_extra, const std::string& tag,
                const std::string& sim_extra = "") {
  static int counter = 0;
  PairRun r;
  r.dir = std::string(STRIDE_BINARY_DIR) + "/test_perceptive_" + std::to_string(getpid()) + "_" + tag;
  std::system(("mkdir -p " + r.dir).c_str());
  const std::string url = "udpm://239.255.76.67:" + std::to_string(60000 + (getpid() * 7 + counter++) % 5000) +
                          "?ttl=0&recv_buf_size=4194304";  // depth frames are large: a small socket buffer drops them under load
  const std::string dur = std::to_string(duration);
  const std::string sim = bin("stride_sim") + " --scenario " + scenarioPath(scenario) + " --duration " + dur + " --lcm-url '" +
                          url + "' --lockstep-timeout-s 10 " + sim_extra + " > " + r.dir + "/sim.out 2> " + r.dir + "/sim.err";
  const std::string onb = bin("stride_onboard") + " --scenario " + scenarioPath(scenario) + " --gait trot --duration " + dur +
                          " --lcm-url '" + url + "' --stream-end-timeout-s 20 --tracking-csv " + r.dir + "/tracking.csv " +
                          onboard_extra + " > " + r.dir + "/onboard.out 2> " + r.dir + "/onboard.err";
  {
    std::ofstream script(r.dir + "/run.sh");
    script << "[ \"$(id -u)\" = 0 ] && ip link set lo up 2> /dev/null && ip route add 224.0.0.0/4 dev lo 2> /dev/null\n"
           << onb << " &\nopid=$!\n" << sim << "\ns=$?\nwait $opid\no=$?\necho \"sim $s onboard $o\" > " << r.dir
           << "/rc\n[ $s = 0 ] && [ $o = 0 ]\n";
  }
  static const bool can_unshare = std::system("unshare -n true > /dev/null 2>&1") == 0;
  const std::string cmd = (can_unshare ? "unshare -n bash " : "bash ") + r.dir + "/run.sh";
  const int st = std::system(cmd.c_str());
  r.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  try {
    r.sim = nlohmann::json::parse(lastJsonLine(r.dir + "/sim.out"));
    r.onboard = nlohmann::json::parse(lastJsonLine(r.dir + "/onboard.out"));
  } catch (...) {
  }
  std::ifstream e(r.dir + "/onboard.err");
  std::stringstream ss;
  ss << e.rdbuf();
  r.log = ss.str().substr(0, 3000);
  return r;
}

// A number from a summary, or `otherwise` when missing or null (fell_time_s is null without a fall).
double num(const nlohmann::json& j, const char* key, double otherwise = 0.0) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : otherwise;
}

struct Figures {
  double min_executed_edge_m = 1e9;
  int executed = 0;
  bool fell = true;
  double final_x = 0.0;
};

Figures report(const std::string& what, const PairRun& r, const std::string& scenario) {
  Figures f;
  const auto sc = stride::scenario::loadScenarioFile(scenarioPath(scenario));
  const stride::runtime::SceneTruth truth(sc.boxes);
  for (const auto& p : executedFootholds(r.dir + "/tracking.csv")) {
    f.min_executed_edge_m = std::min(f.min_executed_edge_m, truth.distanceToEdge(p[0], p[1]));
    ++f.executed;
  }
  const auto& o = r.onboard;
  const auto& s = r.sim;
  f.fell = s.value("fell", true);
  f.final_x = s["final_base"].value("x", 0.0);
  const auto& mc = o["map_check"];
  std::printf(
      "%s: fell %d (%s at %.2f s), final x %.2f m, distance %.2f m | perception %s, updates %lld, ms p50 %.1f p99 %.1f max %.1f, "
      "map age at MPC use p50 %.0f p99 %.0f max %.0f ms, frames received %lld fused %lld ignored(fault) %lld, dropouts %lld, "
      "longest gap %.2f s | map RMSE measured cells %.4f m (%lld), off edges %.4f m (%lld cells, worst snapshot %.4f, max |e| %.3f) | "
      "footholds: executed %d, min distance to a true edge %.3f m; planned touchdowns %lld, min %.3f m | MPC cycles %lld, "
      "replans %lld, fallbacks %lld, solve p50 %.0f ms | wall %.0f s\n",
      what.c_str(), f.fell, s.value("fell_reason", "").c_str(), num(s, "fell_time_s"), f.final_x, s.value("distance_m", 0.0),
      o.value("perception", "?").c_str(), o.value("perception_updates", 0LL), o["perception_ms"].value("p50", 0.0),
      o["perception_ms"].value("p99", 0.0), o["perception_ms"].value("max", 0.0), o["map_age_ms"].value("p50", 0.0),
      o["map_age_ms"].value("p99", 0.0), o["map_age_ms"].value("max", 0.0), o.value("depth_frames_received", 0LL),
      o.value("depth_frames_fused", 0LL), o.value("depth_frames_ignored_fault", 0LL), o.value("dropouts", 0LL),
      o.value("longest_depth_gap_s", 0.0), mc.value("rmse_m", 0.0), mc.value("cells", 0LL), mc.value("rmse_off_edges_m", 0.0),
      mc.value("cells_off_edges", 0LL), mc.value("worst_snapshot_rmse_off_edges_m", 0.0), mc.value("max_abs_error_off_edges_m", 0.0),
      f.executed, f.min_executed_edge_m, o.value("planned_footholds", 0LL),
      o["min_planned_foothold_edge_distance_m"].is_number() ? o["min_planned_foothold_edge_distance_m"].get<double>() : -1.0,
      o.value("mpc_cycles", 0LL), o.value("replans", 0LL), o.value("mpc_fallbacks", 0LL), o["solve_ms"].value("p50", 0.0),
      s.value("wall_time_s", 0.0));
  std::fflush(stdout);
  return f;
}

// What every perceiving run must show, whatever the walk does.
void expectPerceptionHealthy(const PairRun& r) {
  const auto& o = r.onboard;
  EXPECT_EQ(o.value("perception", ""), "on");
  EXPECT_GT(o.value("perception_updates", 0), 0);
  EXPECT_GT(o.value("depth_frames_fused", 0), 0);
  EXPECT_EQ(o.value("watermark_timeouts", -1), 0) << "the lockstep watermark always came";
  // perception_ms is wall time on whatever this machine is running besides (lockstep runs do not
  // depend on it; printed above): the p99 <= 30 ms is stride_bench perception's to show.
  EXPECT_GT(o["perception_ms"].value("p50", 0.0), 0.0);
  EXPECT_LE(o["map_check"].value("rmse_off_edges_m", 1.0), 0.01) << "map RMSE on measured cells off edges";
  EXPECT_GT(o["map_check"].value("cells_off_edges", 0), 1000);
}

}  // namespace

// The step: the MPC plans on the perceived map (not the boxes); the map is checked against the
// scene and the trot's figures printed. The walk's crossings are asserted by
// WalkGait.WalkPerceivingGoesUp/DownATwentyCentimetreStepWithoutAFall (test_walk_gait), the
// trot's onto a plateau by TrotGait.TrotPerceivingGoesUpATwentyCentimetreStepOntoAPlateau.
TEST(Perceptive, StepUpIsMappedAndPlannedOn) {
  // A fall would end the run: on its side the robot maps the scene from poses the map is not
  // made for, and frames without ground leave the map older.
  const PairRun r = runPair("step_up_0.20.yaml", 6.0, "--perception on", "up_map", "--stop-on-fall");
  ASSERT_TRUE(r.ok()) << r.log;
  report("step up 0.20 m, first 6 s", r, "step_up_0.20.yaml");
  expectPerceptionHealthy(r);
  const auto& o = r.onboard;
  EXPECT_GE(o.value("map_uses", 0), o.value("mpc_cycles", 1 << 30)) << "every MPC cycle planned on a map";
  EXPECT_LE(o["map_age_ms"].value("max", 1e9), 1000.0 / 6.0 + 10.0) << "at most one perception period old";
  EXPECT_NE(o.value("terrain", "").find("height map"), std::string::npos);
}

// A 2 s dropout on flat ground (the scenario's faults block: stride_sim sends no depth frames in
// 3-5 s): the MPC goes on planning on the last map, aged.
TEST(Perceptive, TwoSecondDepthDropoutKeepsTheAgedMapAndTheTrotGoesOn) {
  const PairRun r = runPair("flat_depth_dropout.yaml", 7.0, "--perception on", "dropout");
  ASSERT_TRUE(r.ok()) << r.log;
  const Figures f = report("2 s dropout (flat, 3-5 s)", r, "flat_depth_dropout.yaml");
  const auto& o = r.onboard;
  EXPECT_GE(r.sim["faults"].value("depth_frames_dropped", 0), 22) << "both cameras silent in the window";
  EXPECT_GE(o.value("dropouts", 0), 1);
  EXPECT_GE(o.value("longest_depth_gap_s", 0.0), 1.99);
  EXPECT_GE(o["map_age_ms"].value("max", 0.0), 1990.0) << "the MPC planned on the aged map";
  EXPECT_EQ(o.value("watermark_timeouts", -1), 0) << "no frames came, and no release waited for them";
  EXPECT_LE(o["map_check"].value("rmse_off_edges_m", 1.0), 0.01);
  EXPECT_FALSE(f.fell) << r.sim.value("fell_reason", "");
  EXPECT_GT(r.sim.value("distance_m", 0.0), 0.6) << "the trot went on through the dropout";
}

// The onboard's own fault switch (frames discarded on receipt) gives the same picture.
TEST(Perceptive, OnboardDepthDropoutSwitchDiscardsTheWindow) {
  const PairRun r = runPair("flat_goal_3m.yaml", 4.5, "--perception on --depth-dropout 2,2", "dropout_onboard");
  ASSERT_TRUE(r.ok()) << r.log;
  const auto& o = r.onboard;
  EXPECT_GE(o.value("depth_frames_ignored_fault", 0), 22);
  EXPECT_GE(o.value("longest_depth_gap_s", 0.0), 1.99);
  EXPECT_GE(o["map_age_ms"].value("max", 0.0), 1990.0);
}

TEST(Perceptive, SeededStairStepCourseIsMappedWithinOneCentimetre) {
  // The paper's distribution (steps 0.25-1 m apart, -0.16..0.16 m, edge yaw +-15 deg), seed 7,
  // with the simulator's depth noise on. Only the perception is asserted; the crossing's outcome
  // is printed (see the issue report). A fall ends the run: a robot on its side looks at the
  // scene from poses the map was not made for (a run that fell at 3.7 s and went on to 8 s had
  // 3.1 cm RMSE off edges, the runs that did not fall 1.1-1.3 mm).
  const PairRun r = runPair("stepping_course.yaml", 8.0, "--perception on", "course", "--stop-on-fall");
  ASSERT_TRUE(r.ok()) << r.log;
  report("stepping course (seed 7), first 8 s", r, "stepping_course.yaml");
  expectPerceptionHealthy(r);
  EXPECT_TRUE(r.sim.value("noise", false)) << "the course runs with sensor noise";
}
