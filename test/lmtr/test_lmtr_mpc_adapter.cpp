// LmtrCycleInitializer inside the MPC's interface: prepare() gives the task LMTR decodes (its
// final pose as goal, its timing as gait), guess() a guess of the problem's size. The model is
// hand-made (a zero decoder whose tau_mean is a known segment): enough to check the wiring.

#include <stride/lmtr/mpc_adapter.hpp>
#include <stride/planner/robot_model.hpp>
#include <stride/robot/robot_description.hpp>

#include <gtest/gtest.h>

using namespace stride;

TEST(LmtrMpcAdapter, PrepareAndGuessThroughTheCycleInterface) {
  lmtr::LmtrModel m;
  m.x_dim = 27;
  m.z_dim = 2;
  m.tau_dim = lmtr::kTauDim;
  lmtr::DenseLayer layer;
  layer.weight = lmtr::RowMatrixXd::Zero(lmtr::kTauDim, 29);
  layer.bias = Eigen::VectorXd::Zero(lmtr::kTauDim);
  m.decoder.push_back(layer);
  m.x_mean = Eigen::VectorXd::Zero(27);
  m.x_std = Eigen::VectorXd::Ones(27);
  // tau_mean: a segment that ends 0.3 m ahead, 0.05 m to the left (robot-relative), lifting
  // each foot at 0.2 s with 0.3 s swings.
  m.tau_mean = Eigen::VectorXd::Zero(lmtr::kTauDim);
  const int last = (lmtr::kSegmentBaseNodes - 1) * planner::base_var::kStride;
  m.tau_mean[last] = 0.3;
  m.tau_mean[last + 1] = 0.05;
  for (int i = 0; i < 4; ++i) {
    const int f = planner::base_var::kStride * lmtr::kSegmentBaseNodes + i * lmtr::kFootTauDim;
    m.tau_mean[f + planner::foot_var::kStance1Duration] = 0.2;
    m.tau_mean[f + planner::foot_var::kSwingDuration] = 0.3;
  }
  m.tau_std = Eigen::VectorXd::Ones(lmtr::kTauDim);
  m.lookup_weights = Eigen::VectorXd::Ones(27);
  m.pairs_x = lmtr::RowMatrixXd::Zero(1, 27);
  m.pairs_z = lmtr::RowMatrixXd::Zero(1, 2);
  auto init = std::make_unique<lmtr::LmtrInitializer>(std::make_shared<const lmtr::LmtrModel>(m), lmtr::TaskKind::kFlat);
  lmtr::LmtrCycleInitializer adapter(std::move(init));
  mpc::CycleInitializer& cycle = adapter;
  EXPECT_STREQ(cycle.name(), "lmtr");

  const planner::PlannerModel pm =
      planner::makePlannerModel(robot::RobotDescription::fromUrdfFile(robot::RobotDescription::defaultUrdfPath()));
  planner::Task task = planner::standingTask(pm, std::make_shared<terrain::FlatTerrain>(0.0), 1.0, 2.0, M_PI / 2);
  task.horizon = 1.2;
  const planner::Task prepared = cycle.prepare(task, mpc::UserGoal{1.0, 5.0, M_PI / 2});
  // Robot-relative (0.3, 0.05) at heading 90 deg is world (-0.05, +0.3) from the start.
  EXPECT_NEAR(prepared.goal.x, 1.0 - 0.05, 1e-9);
  EXPECT_NEAR(prepared.goal.y, 2.0 + 0.3, 1e-9);
  EXPECT_NEAR(prepared.goal.yaw, M_PI / 2, 1e-9);
  EXPECT_FALSE(prepared.goal.stop);
  // All four feet lifting at 0.2 s for 0.3 s would fly: the gait repair delays the second pair
  // (LF first, then RF, LH, RH by index among equal lift-offs) until the first has landed + 0.05 s.
  EXPECT_NEAR(prepared.gait.offsets[0] * 1.2, 0.2, 1e-9);
  EXPECT_NEAR(prepared.gait.offsets[1] * 1.2, 0.2, 1e-9);
  EXPECT_NEAR(prepared.gait.offsets[2] * 1.2, 0.55, 1e-9);
  EXPECT_NEAR(prepared.gait.offsets[3] * 1.2, 0.55, 1e-9);
  adapter.options().repair_overlaps = false;
  const planner::Task unrepaired = cycle.prepare(task, mpc::UserGoal{1.0, 5.0, M_PI / 2});
  for (double o : unrepaired.gait.offsets) EXPECT_NEAR(o * 1.2, 0.2, 1e-9);
  // gamma is the user goal brought within 1.6 s x (speed now + 0.1 m/s) = 0.16 m of a standing
  // robot (x's goal_dx, robot-relative forward); without the speed step within 1.1 m.
  EXPECT_NEAR(adapter.lmtr().x()[lmtr::kChiDim], 0.16, 1e-9);
  adapter.options().speed_step = 0.0;
  cycle.prepare(task, mpc::UserGoal{1.0, 5.0, M_PI / 2});
  EXPECT_NEAR(adapter.lmtr().x()[lmtr::kChiDim], 1.1, 1e-9);
  adapter.options().speed_step = 0.1;
  planner::TrajectoryProblem problem(pm, planner::PlannerParams{}, prepared);
  const std::vector<double> x0 = cycle.guess(problem, nullptr, 0.0);
  EXPECT_EQ(static_cast<int>(x0.size()), problem.numVariables());
}
