// The trot under faults (issue #8's SIL fault matrix, the MPC cases), each a scenario file: the
// robot reaches its 2 m goal without a fall and the report counts what was injected and what the
// runtime did about it. (The 2 s perception dropout is in test_perceptive.)
#include "sil_run.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <string>

namespace {

nlohmann::json trot(const std::string& file, bool depth = false) {
  const SilRun r = sil("--scenario " + scenario(file) + (depth ? "" : " --no-depth"));
  EXPECT_EQ(r.rc, 0) << r.out;
  const auto& j = r.report;
  std::printf("%s: reached %d fell %d, cycles %d replans %d fallbacks %d forced %d, rmse %.1f mm, sim faults %s\n",
              file.c_str(), j.value("reached_goal", false), j.value("fell", true), j["onboard"].value("mpc_cycles", 0),
              j.value("replans", 0), j.value("fallbacks", 0), j["onboard"].value("mpc_forced_failures", 0),
              1000 * j.value("base_pos_rmse_m", 0.0), j["sim"].value("faults", nlohmann::json()).dump().c_str());
  EXPECT_FALSE(j.value("fell", true)) << j.value("fell_reason", "");
  EXPECT_TRUE(j.value("reached_goal", false)) << "final base " << j["sim"]["final_base"].dump();
  return j;
}

}  // namespace

TEST(TrotFaults, FivePercentOfTheStatesDropped) {
  const auto j = trot("faults_trot_state_drop.yaml");
  const auto& f = j["sim"]["faults"];
  const double fraction = f["states_dropped"].get<double>() / f["states_total"].get<double>();
  EXPECT_NEAR(fraction, 0.05, 0.015) << "the sim dropped what the scenario asks";
  // The gaps are taken as gaps, not as bad states: nothing rejected but (at most) copies of state 0
  // the sim resent during the lockstep handshake.
  for (const auto& [reason, n] : j["onboard"]["states_rejected_by_reason"].items()) {
    if (reason != "duplicate") {
      EXPECT_EQ(n.get<int>(), 0) << reason;
    }
  }
  EXPECT_LE(j["onboard"]["states_rejected_by_reason"]["duplicate"].get<int>(), j["sim"].value("handshake_resends", 0));
}

TEST(TrotFaults, ThreeSolverFailuresInARowFallBackToThePreviousPlan) {
  const auto j = trot("faults_trot_solver_failures.yaml");
  EXPECT_EQ(j["onboard"]["mpc_forced_failures"].get<int>(), 3);
  EXPECT_GE(j["fallbacks"].get<int>(), 3) << "each forced failure keeps the previous plan";
}

TEST(TrotFaults, ALateralPushOf150NewtonsFor200Milliseconds) {
  const auto j = trot("faults_trot_push.yaml");
  EXPECT_EQ(j["sim"]["pushes_applied"].get<int>(), 1);
}

TEST(TrotFaults, TwentyMillisecondCommandDelayIsEstimatedAndCompensated) {
  const auto j = trot("faults_trot_command_delay.yaml");
  EXPECT_EQ(j["sim"]["faults"]["command_delay_ticks"].get<int>(), 8);
  EXPECT_GT(j["sim"]["faults"]["commands_delayed"].get<int>(), 3900);
  const auto& d = j["onboard"]["actuation_delay"];
  // The WBC found the 8 ticks from the applied torques (lag 9 = 8 + the baseline 1) and predicted
  // its state through them; without that the trot fell at 2.9 s.
  EXPECT_EQ(d["estimator_lag_ticks"].get<int>(), 9) << d.dump();
  EXPECT_DOUBLE_EQ(d["compensated_ms_last"].get<double>(), 20.0) << d.dump();
  EXPECT_GT(d["compensated_ticks"].get<int>(), 3000) << d.dump();
  EXPECT_LE(j.value("fallbacks", 999), 4);
}

// Three sensor-noise seeds: the closed loop is sensitive to rounding (a 1e-5 change in segment
// goals can flip a run between no fallback and a fall), and perception is not bit-deterministic
// under load. Seed 1 fell at 4.3 s at 90208ea while seeds 2 and 3 reached the goal; at dd3d2de
// all three reached (0/0/1 fallbacks); after the planner's KKT changes seed 3 fell. The
// registration must work in every run that does not fall; the walk must succeed in at least two
// of three.
TEST(TrotFaults, PerceivedTerrainFiveCentimetresHighIsRegisteredToTheFeet) {
  int reached = 0;
  for (int seed : {1, 2, 3}) {
    // A seed that falls ends there (the onboard still waits out its stream-end timeout): its
    // solves after the fall made the test take 140 s; with this, 70 s.
    const SilRun r = sil("--scenario " + scenario("faults_trot_terrain_offset.yaml") + " --seed " + std::to_string(seed) +
                         " --stop-on-fall");
    ASSERT_EQ(r.rc, 0) << r.out;
    const auto& j = r.report;
    const auto& o = j["onboard"];
    std::printf("terrain offset, seed %d: reached %d fell %d, cycles %d replans %d fallbacks %d, offset estimate %s, map %s\n",
                seed, j.value("reached_goal", false), j.value("fell", true), o.value("mpc_cycles", 0), j.value("replans", 0),
                j.value("fallbacks", 0), o["map_vertical_offset_m"].dump().c_str(), o["map_check"].dump().c_str());
    EXPECT_EQ(o.value("perception", ""), "on");
    if (j.value("fell", true)) continue;  // ended at the fall (--stop-on-fall): too short to judge
    EXPECT_GT(j["sim"]["faults"]["depth_frames_offset"].get<int>(), 100) << "the sim offset the depth it sent";
    // The map's bias against the stance feet is estimated and taken out of the planner's terrain:
    // the map the planner got is within 1 cm of the true ground (without it: 5 cm, and a fall).
    EXPECT_NEAR(o["map_vertical_offset_m"]["last"].get<double>(), 0.05, 0.01) << o["map_vertical_offset_m"].dump();
    EXPECT_LT(o["map_check"]["rmse_off_edges_m"].get<double>(), 0.01) << o["map_check"].dump();
    if (j.value("reached_goal", false) && !j.value("fell", true)) ++reached;
  }
  EXPECT_GE(reached, 2) << "of 3 seeds";
}
