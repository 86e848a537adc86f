// Issue #5's walk: one foot at a time, 3 s horizon (the paper's walk), replanned at 10 Hz, to a
// goal 3 m ahead (the robot stops there; about 40 s of wall time, the walk's solves take ~150 ms)
// and to a goal 1 m sideways turned by 90 degrees.
#include "sil_run.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

TEST(WalkGait, WalkReachesAGoalThreeMetresAheadAndStopsThere) {
  const SilRun r = sil("--scenario " + scenario("flat_walk_3m.yaml") + " --no-depth");
  ASSERT_EQ(r.rc, 0) << r.out;
  const auto& j = r.report;
  const auto& o = j["onboard"];
  std::printf("walk 3 m: reached %d at %s s, fell %d, final %s, rmse %.1f mm %.2f deg, cycles %d replans %d fallbacks %d, "
              "solve p50 %.0f ms, joints over the last second %.3f rad/s\n",
              j.value("reached_goal", false), j["sim"]["goal_reached_at_s"].dump().c_str(), j.value("fell", true),
              j["sim"]["final_base"].dump().c_str(), 1000 * j.value("base_pos_rmse_m", 0.0), j.value("base_rot_rmse_deg", 0.0),
              o.value("mpc_cycles", 0), j.value("replans", 0), j.value("fallbacks", 0), j["solve_ms"].value("p50", 0.0),
              j.value("max_joint_speed_last_s", 0.0));
  EXPECT_EQ(j.value("gait", ""), "walk");
  EXPECT_DOUBLE_EQ(o.value("horizon_s", 0.0), 3.0);
  EXPECT_FALSE(j.value("fell", true)) << j.value("fell_reason", "");
  EXPECT_TRUE(j.value("reached_goal", false)) << "final base " << j["sim"]["final_base"].dump();
  EXPECT_LT(j.value("base_pos_rmse_m", 1.0), 0.03);
  const int cycles = o.value("mpc_cycles", 0);
  EXPECT_GT(cycles, 200) << "about 27 s of walking at 10 Hz";
  EXPECT_LE(j.value("fallbacks", 999), cycles / 50) << "under 2% of the cycles fall back";
  // Stopped at the goal: no replanning there, the joints at rest over the run's last second,
  // which starts at least 2 s after the arrival (the scenario runs 34 s; the robot arrives at
  // ~29.5 s and its joints settle below 0.05 rad/s by then).
  EXPECT_GE(o.value("goal_arrivals", 0), 1);
  ASSERT_TRUE(j["sim"]["goal_reached_at_s"].is_number());
  EXPECT_LE(j["sim"]["goal_reached_at_s"].get<double>(), 31.0);
  EXPECT_GT(o.value("mpc_at_goal_cycles", 0), 0);
  EXPECT_LT(j.value("max_joint_speed_last_s", 99.0), 0.5);
}

// The walk to a goal 1 m to the left, turned by 90 degrees (lockstep: reached at 13.8-15.8 s with
// no fallback; 26-53 s of wall time here).
TEST(WalkGait, WalkReachesAGoalOneMetreSidewaysTurnedNinetyDegrees) {
  const SilRun r = sil("--scenario " + scenario("flat_walk_side_turn.yaml") + " --no-depth");
  ASSERT_EQ(r.rc, 0) << r.out;
  const auto& j = r.report;
  const auto& o = j["onboard"];
  std::printf("walk sideways + 90 deg: reached %d at %s s, fell %d, final %s, yaw error %.2f deg, rmse %.1f mm %.2f deg, "
              "cycles %d replans %d fallbacks %d, solve p50 %.0f ms\n",
              j.value("reached_goal", false), j["sim"]["goal_reached_at_s"].dump().c_str(), j.value("fell", true),
              j["sim"]["final_base"].dump().c_str(), j["sim"].value("goal_yaw_error_deg", 999.0), 1000 * j.value("base_pos_rmse_m", 0.0),
              j.value("base_rot_rmse_deg", 0.0), o.value("mpc_cycles", 0), j.value("replans", 0), j.value("fallbacks", 0),
              j["solve_ms"].value("p50", 0.0));
  EXPECT_EQ(j.value("gait", ""), "walk");
  EXPECT_DOUBLE_EQ(o.value("horizon_s", 0.0), 3.0);
  expectPlannedWalkToGoal(j, 100);  // about 14 s of walking at 10 Hz
  EXPECT_LT(std::abs(j["sim"].value("goal_yaw_error_deg", 999.0)), 5.0);
  EXPECT_GE(o.value("goal_arrivals", 0), 1);
}

// Issue #6's 0.20 m step, down, walked on the scenario's true terrain (no depth, so the lockstep
// run is deterministic): the swing path rows keep the swings off the edge, the planned footholds
// keep >= 3 cm from it. Measured when added: goal at 22.4 s, no body contact, 19 of 204 cycles
// fall back (not yet the flat walk's < 2%), footholds >= 4.9 cm from the edge; ~45 s of wall time.
TEST(WalkGait, WalkGoesDownATwentyCentimetreStepWithoutAFall) {
  const SilRun r = sil("--scenario " + scenario("step_down_0.20.yaml") + " --no-depth --gait walk --duration 30");
  ASSERT_EQ(r.rc, 0) << r.out;
  const auto& j = r.report;
  const auto& o = j["onboard"];
  const double edge = o["min_planned_foothold_edge_distance_m"].is_number() ? o["min_planned_foothold_edge_distance_m"].get<double>() : -1.0;
  std::printf("walk down 0.20 m: reached %d at %s s, fell %d (%s), final %s, cycles %d replans %d fallbacks %d, "
              "planned footholds %d, min distance to the edge %.3f m\n",
              j.value("reached_goal", false), j["sim"]["goal_reached_at_s"].dump().c_str(), j.value("fell", true),
              j.value("fell_reason", "").c_str(), j["sim"]["final_base"].dump().c_str(), o.value("mpc_cycles", 0),
              j.value("replans", 0), j.value("fallbacks", 0), o.value("planned_footholds", 0), edge);
  EXPECT_FALSE(j.value("fell", true)) << j.value("fell_reason", "");
  EXPECT_TRUE(j.value("reached_goal", false)) << "final base " << j["sim"]["final_base"].dump();
  EXPECT_GT(o.value("planned_footholds", 0), 20);
  EXPECT_GE(edge, 0.03) << "planned footholds at least 3 cm from the edge";
  EXPECT_EQ(j.value("replans", 0) + j.value("fallbacks", 0), o.value("mpc_cycles", -1));
}

// Issue #6's 0.20 m step walked PERCEIVING: stride_sim publishes depth, the onboard maps it at
// 6 Hz and every MPC cycle plans on that map, not on the scene's boxes. Footholds are checked
// against the true edge (x = 1.0 across the whole width): the planned touchdowns (summary) and
// the executed ones (the measured feet in mid-stance, tracking CSV). Since 47feab8 lockstep
// perceiving runs repeat (the same digest twice), so each of these is one deterministic run.
namespace {
// What every perceiving run over steps must show: printed in one line, then asserted. Footholds:
// at least min_planned planned and min_executed executed ones, none closer than min_edge to an
// edge (planned_edge / executed_edge: the runs' minima).
void expectPerceivingRunSucceeded(const SilRun& r, const std::string& label, double planned_edge, int executed,
                                  double executed_edge, double min_edge, int min_planned, int min_executed) {
  const auto& j = r.report;
  const auto& o = j["onboard"];
  std::printf("%s perceiving: reached %d at %s s, fell %d (%s at %s s), final %s, cycles %d replans %d fallbacks %d, "
              "map uses %d, map RMSE off edges %.4f m | footholds: planned %d, min distance to an edge %.3f m; executed %d, "
              "min %.3f m | solve p50 %.0f ms, wall %.0f s\n",
              label.c_str(), j.value("reached_goal", false), j["sim"]["goal_reached_at_s"].dump().c_str(), j.value("fell", true),
              j.value("fell_reason", "").c_str(), j["sim"]["fell_time_s"].dump().c_str(), j["sim"]["final_base"].dump().c_str(),
              o.value("mpc_cycles", 0), j.value("replans", 0), j.value("fallbacks", 0), o.value("map_uses", 0),
              o["map_check"].value("rmse_off_edges_m", -1.0), o.value("planned_footholds", 0), planned_edge, executed, executed_edge,
              j["solve_ms"].value("p50", 0.0), j.value("wall_time_s", 0.0));
  EXPECT_EQ(o.value("perception", ""), "on");
  EXPECT_NE(o.value("terrain", "").find("height map"), std::string::npos);
  EXPECT_GE(o.value("map_uses", 0), o.value("mpc_cycles", 1 << 30)) << "every MPC cycle planned on the perceived map";
  EXPECT_LE(o["map_check"].value("rmse_off_edges_m", 1.0), 0.01);
  EXPECT_FALSE(j.value("fell", true)) << j.value("fell_reason", "");
  EXPECT_TRUE(j.value("reached_goal", false)) << "final base " << j["sim"]["final_base"].dump();
  EXPECT_GT(o.value("planned_footholds", 0), min_planned);
  EXPECT_GE(planned_edge, min_edge) << "planned footholds' distance from an edge";
  EXPECT_GT(executed, min_executed);
  EXPECT_GE(executed_edge, min_edge) << "executed footholds' distance from an edge";
  const int cycles = o.value("mpc_cycles", 0);
  EXPECT_EQ(j.value("replans", 0) + j.value("fallbacks", 0), cycles);
  EXPECT_LE(j.value("fallbacks", 999), cycles / 10) << "under 10% of the cycles fall back";
}

// edges: the true edges' x (each across the whole width) the executed footholds are checked against.
void expectPerceivingStepRun(const std::string& scenario_file, const std::string& gait, double duration,
                             const std::vector<double>& edges, const std::string& what, const std::string& extra = "") {
  const std::string dir = std::string(STRIDE_BINARY_DIR) + "/test_walk_gait_" + std::to_string(getpid()) + "_" + gait + "_" + what;
  const SilRun r = sil("--scenario " + scenario(scenario_file) + " --gait " + gait + " --duration " + std::to_string(duration) +
                       " --stop-on-fall --artifacts " + dir + extra);
  ASSERT_EQ(r.rc, 0) << r.out;
  const auto& o = r.report["onboard"];
  const double planned_edge =
      o["min_planned_foothold_edge_distance_m"].is_number() ? o["min_planned_foothold_edge_distance_m"].get<double>() : -1.0;
  double executed_edge = 1e9;
  int executed = 0;
  for (const auto& p : executedFootholds(dir + "/tracking.csv")) {
    for (const double edge_x : edges) executed_edge = std::min(executed_edge, std::abs(p[0] - edge_x));
    ++executed;
  }
  expectPerceivingRunSucceeded(r, gait + " " + what + " 0.20 m", planned_edge, executed, executed_edge, 0.03, 20, 40);
}
}  // namespace

// Measured when added (47feab8): goal at 23.8 s, 7 of 222 cycles fall back, planned footholds
// >= 5.9 cm and executed >= 5.6 cm from the edge, 42-50 s of wall time. Not robust yet: with the
// start moved 5, 10, 15 cm ahead it reached, with 2.5 and 20 cm it fell (8.7 s, a hind thigh;
// 9.9 s, a hind shank on the riser). With the walk's keep-outs (session 10): goal at 28.14 s,
// 6 of 264 fall back, >= 8.8 / 9.0 cm (the hind feet wait 0.92 x 0.20 + 2 cm before the riser);
// from starts moved 2.5, 5, 10, 15, 20 cm: 5, 15, 20 reach, 2.5 and 10 fall (14.1 s LF shank,
// 7.5 s LF thigh on the edge).
TEST(WalkGait, WalkPerceivingGoesUpATwentyCentimetreStepWithoutAFall) {
  expectPerceivingStepRun("step_up_0.20.yaml", "walk", 34.0, {1.0}, "up");
}

// Measured (6a9eef9): goal at 23.68 s, 8 of 215 cycles fall back, planned >= 5.1 cm and executed
// >= 4.3 cm from the edge. Before 47feab8, when runs differed by whether tick 0's depth frame
// was fused, it reached in 8 of 10. Not robust yet: with the start moved 5 and 10 cm ahead it fell (9.3 s, 11.4 s,
// a hind thigh). With the walk's keep-outs (session 10): goal at 20.80 s, 3 of 189 fall back,
// >= 6.0 / 7.1 cm; from starts moved 2.5, 5, 10, 15, 20 cm all five reach (18.7-23.0 s).
TEST(WalkGait, WalkPerceivingGoesDownATwentyCentimetreStepWithoutAFall) {
  expectPerceivingStepRun("step_down_0.20.yaml", "walk", 28.0, {1.0}, "down");
}


// The trot (10 Hz, 1.2 s horizon) up the perceived 0.20 m step onto a 3 m plateau, the goal 2 m
// onto it (step_up_0.20 puts its goal on the box's far edge, where the trot's front feet end at a
// drop: there it reached at 10.08 s with a foothold 1.3 cm from that edge). Both edges are
// checked. Measured when added (session 7): goal at 9.61 s, 3 of 80 cycles fall back, planned
// footholds >= 7.2 cm and executed >= 5.5 cm from an edge. Not robust: from starts moved 5, 10,
// 15 and -10 cm it falls (5.1 s RH shank, 5.5 s tilt, 2.9 s LF shank, 4.6 s RF shank).
TEST(TrotGait, TrotPerceivingGoesUpATwentyCentimetreStepOntoAPlateau) {
  expectPerceivingStepRun("step_up_0.20_plateau.yaml", "trot", 14.0, {1.0, 4.0}, "up_plateau");
}

// The trot (10 Hz, 1.2 s horizon) down the perceived 0.20 m step, with three settings that are
// not the trot's defaults (on step_up_0.20_plateau with all three the trot fell at 4.4 s, RH
// thigh; with the clock alone at 3.9 s, with leg_reach alone at 4.1 s, LF shank; with the
// shadow fill alone it reached at 9.18 s). With the defaults it falls (5.78 s before 9d67494,
// 5.93 s after): the unseen strip past the edge takes the top's height, LH was planned 4.5 cm
// past the true edge onto it and stepped into the air, and the LH shank hit the ground. The settings: shadow_fill_radius_m 0.10 (the walk's: the strip belongs
// to the lower level); clock_lift_offs (mpc::GaitConfig: each foot's lift-offs continued the
// planner's moved ones, the diagonal pairs drifted apart on the step until a foot stood alone
// and the base dropped); leg_reach 0.9 (planner: the range of motion's box let stance feet
// plan past the leg's reach, the knee guard held them short and stance feet slid). Measured
// when added: goal at 7.10 s, 3 of 54 cycles fall back, footholds >= 7.9 cm planned and 7.1 cm
// executed from the edge, knee guard 0 ticks. Not robust: from starts moved -10 cm it reaches
// (6.95 s), from +5 and +10 cm it falls (4.54 s RH shank on the edge after three feet were in
// the air at once, 3.04 s LF shank on the edge while stepping down). Added to these, none got
// more starts through: on all four, --max-speed 0.25 / 0.30 (0), duration_window 0.08 (2, one
// with a foothold 1.4 cm from the edge) / 0.05 (0), leg_reach 0.92 (0), shank_knee_offset_xy
// 0.22 (1); on +5 and +10 cm, leg_reach 0.85 and the walk's riser cost (0 of 2).
TEST(TrotGait, TrotPerceivingGoesDownATwentyCentimetreStepWithShadowFillGaitClockAndLegReach) {
  expectPerceivingStepRun("step_down_0.20.yaml", "trot", 14.0, {1.0}, "down",
                          " --map-param shadow_fill_radius_m=0.1 --map-param clock_lift_offs=1 --planner-param leg_reach=0.9");
}

// Issue #6's stair-step courses walked perceiving: the paper's distribution (edges 0.25-1 m
// apart, height changes -0.16..0.16 m, edge yaw -15..15 deg) over 3 m from x = 1 m, the goal
// at x = 3.6 m on the course. Footholds are checked against the true, yawed edges (the
// summary's distances from SceneTruth: planned touchdowns and the measured feet in mid-stance).
// The walk's defaults (runtime::gaitPreset: hind landings off risers, the shank rows' knee at
// 45 deg, foothold keep-outs 5 cm with steps in place moved over the edge ahead and risers on
// the knee's side kept 0.92 x rise + 2 cm away), 60 s runs of seeds 1-10 (session 10): 8 reach
// (1, 2, 3, 4, 6, 7, 8, 9), 7 with every foothold >= 3 cm from an edge (seed 4: 2.8 cm
// executed); 5 and 10 fall at 13.3 and 24.8 s (LH shank on a riser). Four of the seven are
// run here.
namespace {
// Footholds at least the 3 cm from an edge, planned and executed.
void expectPerceivingCourseRun(int seed, double duration) {
  const std::string file = "stepping_course_walk_" + std::to_string(seed) + ".yaml";
  const SilRun r = sil("--scenario " + scenario(file) + " --duration " + std::to_string(duration) + " --stop-on-fall");
  ASSERT_EQ(r.rc, 0) << r.out;
  const auto& o = r.report["onboard"];
  auto number = [&](const char* key) { return o[key].is_number() ? o[key].get<double>() : -1.0; };
  const double planned_edge = number("min_planned_foothold_edge_distance_m");
  const double executed_edge = number("min_executed_foothold_edge_distance_m");
  EXPECT_EQ(r.report.value("gait", ""), "walk");
  std::printf("foothold keep-outs: %lld rows in %lld of %d cycles, %lld steps in place moved over an edge\n",
              static_cast<long long>(o.value("foothold_keep_outs", int64_t{-1})),
              static_cast<long long>(o.value("cycles_with_foothold_keep_outs", int64_t{-1})), o.value("mpc_cycles", 0),
              static_cast<long long>(o.value("footholds_crossed", int64_t{-1})));
  // The walk's keep-out rows are placed (the first riser is within 0.25 m of the front feet),
  // and steps in place before an edge were moved over it (seeds 1, 2, 3, 6: 6, 8, 6, 6 times).
  EXPECT_GT(o.value("cycles_with_foothold_keep_outs", int64_t{0}), o.value("mpc_cycles", 0) / 4);
  EXPECT_GT(o.value("footholds_crossed", int64_t{0}), 0);
  expectPerceivingRunSucceeded(r, "walk course seed " + std::to_string(seed), planned_edge, o.value("executed_footholds", 0),
                               executed_edge, 0.03, 40, 80);
}
}  // namespace

// Measured when added (session 10, lockstep): goal at 34.47 s, 5 of 317 cycles fall back,
// footholds >= 5.3 cm planned and >= 5.0 cm executed from an edge (before the keep-outs' riser
// margin and crossing: LH's shank on the first riser at 16.0 s).
TEST(WalkGait, WalkPerceivingCrossesSteppingCourseSeed1) { expectPerceivingCourseRun(1, 42.0); }

// Goal at 35.05 s, 1 of 329 fall back, >= 7.4 / 6.7 cm.
TEST(WalkGait, WalkPerceivingCrossesSteppingCourseSeed2) { expectPerceivingCourseRun(2, 42.0); }

// Goal at 34.35 s, 3 of 348 fall back, >= 4.9 / 4.2 cm.
TEST(WalkGait, WalkPerceivingCrossesSteppingCourseSeed3) { expectPerceivingCourseRun(3, 42.0); }

// Goal at 38.44 s, 5 of 366 fall back, >= 4.2 / 3.7 cm.
TEST(WalkGait, WalkPerceivingCrossesSteppingCourseSeed6) { expectPerceivingCourseRun(6, 44.0); }
