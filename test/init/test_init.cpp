// The naive guess (Sec. III-B): meets the initial state and the goal exactly, follows the gait's
// timing, stands its footholds on the terrain, carries the weight in its forces.
#include "../planner/planner_test_util.hpp"

#include <stride/planner/solution.hpp>

#include <gtest/gtest.h>

using namespace stride;
using namespace stride::planner;

TEST(NaiveGuess, MeetsInitialStateGoalAndTerrainOnEveryCase) {
  for (const auto& name : test::caseNames()) {
    const auto tf = test::loadCase(name);
    TrajectoryProblem p(test::robotModel(), PlannerParams{}, tf.task);
    const auto x = init::naiveGuess(p);
    std::vector<double> g(p.numConstraints()), lo(x.size()), hi(x.size());
    p.constraints(x.data(), g.data());
    p.variableBounds(lo.data(), hi.data());
    for (size_t i = 0; i < x.size(); ++i) {
      EXPECT_GE(x[i], lo[i] - 1e-12) << name << " " << p.layout()->variableName(static_cast<int>(i));
      EXPECT_LE(x[i], hi[i] + 1e-12) << name << " " << p.layout()->variableName(static_cast<int>(i));
    }
    for (const auto& gr : p.rowGroups()) {
      if (gr.name != "initial_base" && gr.name != "initial_feet" && gr.name != "goal" && gr.name != "stance_on_terrain")
        continue;
      for (int r = gr.begin; r < gr.begin + gr.count; ++r) EXPECT_NEAR(g[r], 0.0, 1e-9) << name << " " << gr.name;
    }
    const Solution s(p.layout(), x);
    for (int i = 0; i < kNumFeet; ++i) {
      const auto sch = s.schedule(i);
      const auto& f = p.layout()->feet[i];
      EXPECT_NEAR(sch.lift_off - sch.window_start, f.nominal_stance1, 1e-12);
      EXPECT_NEAR(sch.touchdown - sch.lift_off, f.nominal_swing, 1e-12);
    }
    // Vertical forces sum to the weight wherever some foot is in contact.
    const double mg = test::robotModel().mass * test::robotModel().gravity;
    const PlanSample mid = s.sample(0.05);
    double fz = 0.0;
    for (int i = 0; i < kNumFeet; ++i) fz += mid.foot_force[i].z();
    EXPECT_NEAR(fz, mg, 0.2 * mg) << name;
  }
}

TEST(NaiveGuess, PeriodicTrotTimingFromDutyAndCycleFactors) {
  const auto tf = test::loadCase("trot_1.2s_flat");  // d = 0.5, c = 0.5, offsets 0.25 / 0.5
  TrajectoryProblem p(test::robotModel(), PlannerParams{}, tf.task);
  const auto& L = *p.layout();
  // stance + swing = (1 - c) T = 0.6 s, swing = (1 - d) 0.6 = 0.3 s
  for (int i = 0; i < kNumFeet; ++i) EXPECT_NEAR(L.feet[i].nominal_swing, 0.3, 1e-12);
  EXPECT_NEAR(L.feet[0].nominal_stance1, 0.3, 1e-12);  // LF lifts off at 0.25 T
  EXPECT_NEAR(L.feet[1].nominal_stance1, 0.6, 1e-12);  // RF at 0.5 T
  EXPECT_NEAR(L.feet[3].nominal_stance1, 0.3, 1e-12);  // RH with LF
}
