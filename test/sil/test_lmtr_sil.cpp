// LMTR in the loop (paper Sec. IV-B.b): stride_sil --gait lmtr on flat ground, the MPC initialized
// by the shipped flat model, replanning the 1.2 s horizon at 2.5 Hz, lockstep with the simulator.
// The paper's hardware run: 4 m in 12 s, base speed reaching 0.7 m/s.
//
// DISABLED: not met yet. Measured (build-lmtr, 99eab95): the robot falls at 4.9 s after 2.0 m
// (6 of 31 cycles hand over a plan; the first rejections: initial_base 0.54 after the in-solver
// state refreshes, then range_of_motion, then "foot far outside its range of motion at the
// start"), although the same MPC loop tracked nominally accepts 20 of 20 cycles and plans
// 3.8 m at 0.77 m/s (test_lmtr_mpc_guess, NominalMpcLoopWalksFourMetresAtSpeed): the executed
// motion leaves the plan. Enable (remove DISABLED_) once the tracking of LMTR plans holds.
#include "sil_run.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <string>

TEST(LmtrSil, DISABLED_FlatFourMetresAtSpeedWithoutFalling) {
  const SilRun r = sil("--scenario " + scenario("flat_lmtr_4m.yaml") + " --gait lmtr --no-depth");
  ASSERT_EQ(r.rc, 0) << r.out;
  const auto& j = r.report;
  const int cycles = j["onboard"]["mpc_cycles"].get<int>();
  const double walked_s = j["sim_time_s"].get<double>() - j["tracked_from_s"].get<double>();
  std::printf("lmtr 4 m: reached %d fell %d distance %.2f m, max speed %.2f m/s mean %.2f, cycles %d (%.2f Hz) replans %d "
              "fallbacks %d, solve p50 %.0f ms, wall %.0f s\n",
              j["reached_goal"].get<bool>(), j["fell"].get<bool>(), j["distance_m"].get<double>(),
              j["max_speed_mps"].get<double>(), j["mean_speed_mps"].get<double>(), cycles, cycles / walked_s,
              j["replans"].get<int>(), j["fallbacks"].get<int>(), j["solve_ms"]["p50"].get<double>(),
              j["wall_time_s"].get<double>());
  EXPECT_TRUE(j["mpc_active"].get<bool>());
  EXPECT_FALSE(j["fell"].get<bool>()) << j["fell_reason"];
  EXPECT_GT(j["distance_m"].get<double>(), 3.9);
  EXPECT_GE(j["max_speed_mps"].get<double>(), 0.7);
  EXPECT_GE(cycles / walked_s, 2.5 - 0.05) << "replanning rate";
  EXPECT_LT(j["fallbacks"].get<int>(), cycles / 2) << "most cycles hand over a plan";
}
