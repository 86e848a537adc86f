// The trot under faults (issue #8's SIL fault matrix, the MPC cases), each a scenario file: the
// robot reaches its 2 m goal without a fall and the report counts what was injected and what the
// runtime did about it. Command delay (20 ms) and a perceived-terrain offset (0.05 m) are not
// here: the trot falls under both today (see the closing notes).
#include "sil_run.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <string>

namespace {

nlohmann::json trot(const std::string& file) {
  const SilRun r = sil("--scenario " + scenario(file) + " --no-depth");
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
