// Walking through stride_sil: the MPC (heuristic initializer) plans online in one process, the
// whole-body controller tracks, the simulator in the other, lockstep over LCM. A trot to a goal
// 3 m ahead takes about a minute of wall time here (the MPC runs at 0.2-0.3 x real time).
#include "sil_run.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

TEST(Walking, TrotReachesAGoalThreeMetresAheadWithoutFalling) {
  const SilRun r = sil("--scenario " + scenario("flat_goal_3m.yaml") + " --gait trot --no-depth");
  ASSERT_EQ(r.rc, 0) << r.out;
  const auto& j = r.report;
  std::printf("trot 3 m: reached %d fell %d distance %.2f m mean %.2f (to the goal %s) max %.2f m/s, rmse %.1f mm %.2f deg, "
              "cycles %d replans %d fallbacks %d, solve p50 %.0f ms, rtf %.2f\n",
              j["reached_goal"].get<bool>(), j["fell"].get<bool>(), j["distance_m"].get<double>(),
              j["mean_speed_mps"].get<double>(), j["mean_speed_to_goal_mps"].dump().c_str(), j["max_speed_mps"].get<double>(), 1000 * j["base_pos_rmse_m"].get<double>(),
              j["base_rot_rmse_deg"].get<double>(), j["onboard"]["mpc_cycles"].get<int>(), j["replans"].get<int>(),
              j["fallbacks"].get<int>(), j["solve_ms"]["p50"].get<double>(), j["real_time_factor"].get<double>());
  EXPECT_TRUE(j["mpc_active"].get<bool>());
  EXPECT_GT(j["distance_m"].get<double>(), 2.8);
  expectPlannedWalkToGoal(j, 60);  // about 8 s of walking at 10 Hz
  ASSERT_TRUE(j["mean_speed_to_goal_mps"].is_number()) << j.dump();
  EXPECT_GE(j["mean_speed_to_goal_mps"].get<double>(), 0.3) << "walking speed from the first plan to the goal";
}

// Issue #5: the MPC keeps up at 10 Hz with N = 10 iterations per cycle (the paper's count; the
// trot's default is 20). At N <= 10 the trot preset keeps the phase durations within 0.08 s of
// the gait timing (the planner's default window is 0.15 s, gait_presets.cpp has the figures);
// at 20 iterations the trot keeps 0.15: with 0.08 the 150 N push and the 20 ms command delay
// fault runs fell. The refinement solve p99 is printed (the 80 ms target is a figure of the
// report, not asserted: wall time on a shared machine).
TEST(Walking, TrotWithTenIterationsPerCycleReachesTheGoal) {
  const SilRun r = sil("--scenario " + scenario("flat_goal_3m.yaml") +
                       " --gait trot --no-depth --max-iter 10");
  ASSERT_EQ(r.rc, 0) << r.out;
  const auto& j = r.report;
  const auto& refine = j["onboard"]["refinement_solve_ms"];
  std::printf("trot 3 m, N = 10: reached %d fell %d, mean to the goal %s m/s, rmse %.1f mm, cycles %d replans %d fallbacks %d, "
              "refinement solves p50 %.1f p99 %.1f max %.1f ms, rtf %.2f\n",
              j["reached_goal"].get<bool>(), j["fell"].get<bool>(), j["mean_speed_to_goal_mps"].dump().c_str(),
              1000 * j["base_pos_rmse_m"].get<double>(), j["onboard"]["mpc_cycles"].get<int>(), j["replans"].get<int>(), j["fallbacks"].get<int>(),
              refine["p50"].get<double>(), refine["p99"].get<double>(), refine["max"].get<double>(),
              j["real_time_factor"].get<double>());
  expectPlannedWalkToGoal(j, 60);  // with under 2% of the cycles falling back
  EXPECT_EQ(j["onboard"]["planner_duration_window_s"].get<double>(), 0.08) << "the preset's window at N = 10";
}

// Issue #5: a goal 1 m to the left, turned by 90 degrees. Reached at about 6 s of sim time (the
// segment goal limits a sidestep to half the forward step and shrinks it while turning); 9 s
// keeps the test short and leaves 3 s for the approach to vary.
TEST(Walking, TrotReachesAGoalOneMetreSidewaysTurnedNinetyDegrees) {
  const SilRun r = sil("--scenario " + scenario("flat_side_turn.yaml") + " --gait trot --no-depth --duration 9");
  ASSERT_EQ(r.rc, 0) << r.out;
  const auto& j = r.report;
  std::printf("trot sideways + 90 deg: reached %d fell %d at %s s, final %s, mean to the goal %s m/s, rmse %.1f mm %.2f deg, "
              "cycles %d replans %d fallbacks %d, solve p50 %.0f ms\n",
              j["reached_goal"].get<bool>(), j["fell"].get<bool>(), j["sim"]["goal_reached_at_s"].dump().c_str(),
              j["sim"]["final_base"].dump().c_str(), j["mean_speed_to_goal_mps"].dump().c_str(),
              1000 * j["base_pos_rmse_m"].get<double>(), j["base_rot_rmse_deg"].get<double>(),
              j["onboard"]["mpc_cycles"].get<int>(), j["replans"].get<int>(), j["fallbacks"].get<int>(),
              j["solve_ms"]["p50"].get<double>());
  EXPECT_LT(std::abs(j["sim"]["goal_yaw_error_deg"].get<double>()), 5.0);
  expectPlannedWalkToGoal(j, 35);  // about 5 s of walking
}

// Issue #5's endurance run: 330 s of trot on flat ground, the goal moved every 20 s (16 goals
// ahead, sideways, turned by up to 180 degrees). About 2 minutes of wall time here (lockstep
// real-time factor ~3: the MPC rests at each goal).
TEST(Walking, TrotFiveAndAHalfMinutesOfMovingGoalsWithoutFalling) {
  const SilRun r = sil("--scenario " + scenario("flat_long_5min.yaml") + " --gait trot --no-depth --max-wall-s 850");
  ASSERT_EQ(r.rc, 0) << r.out;
  const auto& j = r.report;
  const int cycles = j["onboard"]["mpc_cycles"].get<int>();
  std::printf("trot 5.5 min: fell %d, goals reached %d, final %s, rmse %.2f mm %.3f deg, cycles %d replans %d fallbacks %d, "
              "solve p50 %.0f p99 %.0f ms, rtf %.2f, digest %s\n",
              j["fell"].get<bool>(), j["onboard"]["goal_arrivals"].get<int>(), j["sim"]["final_base"].dump().c_str(),
              1000 * j["base_pos_rmse_m"].get<double>(), j["base_rot_rmse_deg"].get<double>(), cycles, j["replans"].get<int>(),
              j["fallbacks"].get<int>(), j["solve_ms"]["p50"].get<double>(), j["solve_ms"]["p99"].get<double>(),
              j["real_time_factor"].get<double>(), j["trajectory_digest"].get<std::string>().c_str());
  EXPECT_FALSE(j["fell"].get<bool>()) << j["fell_reason"] << " at " << j["sim"]["fell_time_s"];
  EXPECT_DOUBLE_EQ(j["sim_time_s"].get<double>(), 330.0);
  EXPECT_TRUE(j["reached_goal"].get<bool>()) << "final base " << j["sim"]["final_base"].dump();
  EXPECT_GE(j["onboard"]["goal_arrivals"].get<int>(), 16) << "every goal reached in its 20 s";
  EXPECT_LT(j["base_pos_rmse_m"].get<double>(), 0.01);
  EXPECT_LT(j["base_rot_rmse_deg"].get<double>(), 1.0);
  EXPECT_EQ(j["replans"].get<int>() + j["fallbacks"].get<int>(), cycles);
  EXPECT_LE(j["fallbacks"].get<int>(), cycles / 50) << "under 2% of the cycles fall back to the previous plan";
}

TEST(Walking, LockstepTrotIsDeterministic) {
  const std::string args = "--scenario " + scenario("flat_goal_3m.yaml") + " --gait trot --no-depth --duration 3.5";
  const SilRun a = sil(args), b = sil(args);
  ASSERT_EQ(a.rc, 0) << a.out;
  ASSERT_EQ(b.rc, 0) << b.out;
  EXPECT_GT(a.report["replans"].get<int>(), 5) << "the runs must have walked";
  EXPECT_GT(a.report["distance_m"].get<double>(), 0.1);
  EXPECT_EQ(a.report["trajectory_digest"], b.report["trajectory_digest"]);
  EXPECT_EQ(a.report["command_digest"], b.report["command_digest"]);
  EXPECT_EQ(a.report["replans"], b.report["replans"]);
}

// Perceiving (depth on, the 6 Hz map), lockstep runs repeat too. They did not: the simulator sent
// tick 0's depth frame before the onboard had answered the first state, so it was fused in some
// runs and missed in others (21 or 22 of 22 frames by 1.75 s), and the terrain-offset run's seed 3
// fell at 3.10 s or 3.35 s or 3.40 s, or reached, by the machine's load. Now tick 0's frame goes
// out after the handshake, and the MPC plans on the map of the newest perception release at or
// before its cycle, not on one the perception thread made while the MPC was late.
TEST(Walking, PerceivingLockstepTrotIsDeterministic) {
  const std::string args = "--scenario " + scenario("faults_trot_terrain_offset.yaml") + " --seed 3 --duration 2.4";
  const SilRun a = sil(args), b = sil(args);
  ASSERT_EQ(a.rc, 0) << a.out;
  ASSERT_EQ(b.rc, 0) << b.out;
  for (const SilRun* r : {&a, &b}) {
    EXPECT_EQ(r->report["onboard"].value("perception", ""), "on");
    EXPECT_GT(r->report.value("replans", 0), 5) << "the run must have walked";
    EXPECT_EQ(r->report["onboard"].value("depth_frames_fused", -1), r->report["sim"].value("depth_frames", -2))
        << "every frame the simulator sent was fused";
  }
  EXPECT_EQ(a.report["trajectory_digest"], b.report["trajectory_digest"]);
  EXPECT_EQ(a.report["command_digest"], b.report["command_digest"]);
}

// Issue #7: the LMTR initializer onboard (2.5 Hz, 1.2 s horizon, the runtime's flat model, v2)
// trots to a goal 4 m ahead with the base speed above 0.7 m/s (the paper's hardware run).
// Measured (session 15, lockstep, noise seeds 1-10): 10 of 10 reach the goal without a fall at
// 9.5-10.2 s, peak speed 0.95-1.05 m/s, no cycle falling back. This is noise seed 2: without the
// preset's leg_reach 0.85 it falls at 7.9 s (a hind foot placed far forward slides in stance).
TEST(Walking, LmtrTrotCoversFourMetresAboveSevenTenthsOfAMetrePerSecond) {
  const SilRun r = sil("--scenario " + scenario("flat_lmtr_4m.yaml") + " --gait lmtr --no-depth --stop-on-fall --seed 2");
  ASSERT_EQ(r.rc, 0) << r.out;
  const auto& j = r.report;
  const auto& o = j["onboard"];
  EXPECT_NE(o.value("lmtr_model", "").find("lmtr_flat_v2.lmtr"), std::string::npos) << o.value("lmtr_model", "");
  EXPECT_DOUBLE_EQ(o.value("leg_reach", 0.0), 0.85);
  std::printf("lmtr 4 m: reached %d at %s s, fell %d (%s), distance %.2f m, max speed %.2f m/s, cycles %d replans %d fallbacks %d, "
              "%.1f Hz, horizon %.1f s, solve p50 %.0f ms\n",
              j.value("reached_goal", false), j["sim"]["goal_reached_at_s"].dump().c_str(), j.value("fell", true),
              j.value("fell_reason", "").c_str(), j.value("distance_m", 0.0), j.value("max_speed_mps", 0.0), o.value("mpc_cycles", 0),
              j.value("replans", 0), j.value("fallbacks", 0), o.value("mpc_hz", 0.0), o.value("horizon_s", 0.0),
              j["solve_ms"].value("p50", 0.0));
  EXPECT_EQ(o.value("initializer", ""), "lmtr");
  EXPECT_GE(o.value("mpc_hz", 0.0), 2.5);
  EXPECT_DOUBLE_EQ(o.value("horizon_s", 0.0), 1.2);
  EXPECT_FALSE(j.value("fell", true)) << j.value("fell_reason", "");
  EXPECT_TRUE(j.value("reached_goal", false)) << "final base " << j["sim"]["final_base"].dump();
  EXPECT_GE(j.value("distance_m", 0.0), 3.9);
  EXPECT_GE(j.value("max_speed_mps", 0.0), 0.7) << "base speed";
  const int cycles = o.value("mpc_cycles", 0);
  EXPECT_GT(cycles, 15);
  EXPECT_LE(j.value("fallbacks", 999), cycles / 10);
}
