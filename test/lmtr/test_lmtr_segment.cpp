// x / tau encoding over real planner solutions: tau round-trips to the solution's variables,
// x is robot-relative, the goal and gait a segment implies reproduce its final pose and
// lift-offs, the shifted task is a valid next task, and bad models are refused by name.

#include <stride/init/naive_guess.hpp>
#include <stride/lmtr/initializer.hpp>
#include <stride/lmtr_tools/expert.hpp>
#include <stride/planner/robot_model.hpp>
#include <stride/robot/robot_description.hpp>

#include <gtest/gtest.h>

#include <cmath>

using namespace stride;

namespace {

struct Fixture {
  planner::PlannerModel model =
      planner::makePlannerModel(robot::RobotDescription::fromUrdfFile(robot::RobotDescription::defaultUrdfPath()));
  planner::PlannerParams params;
  lmtr_tools::ExpertOptions options;
  lmtr_tools::ShTask sh;
  std::vector<lmtr_tools::ExpertSegment> segments;
  Fixture() {
    options.segments = 3;
    options.max_iterations = 200;
    sh = lmtr_tools::sampleShTask(options, 3);
    segments = lmtr_tools::solveExpert(model, params, sh, options);
  }
};

const Fixture& fixture() {
  static const Fixture f;
  return f;
}

double maxAbsDiff(const std::vector<double>& a, const std::vector<double>& b) {
  double m = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}

}  // namespace

TEST(LmtrSegment, FieldNamesMatchDimensions) {
  EXPECT_EQ(lmtr::xFieldNames(lmtr::TaskKind::kFlat).size(), 27u);
  EXPECT_EQ(lmtr::xFieldNames(lmtr::TaskKind::kTerrain).size(), 35u);
  EXPECT_EQ(lmtr::tauFieldNames().size(), static_cast<std::size_t>(lmtr::kTauDim));
  EXPECT_EQ(lmtr::kTauDim, 356);
}

TEST(LmtrSegment, TauRoundTripsThroughTheLayoutIncludingSwingStarts) {
  const Fixture& f = fixture();
  ASSERT_EQ(f.segments.size(), 3u) << "the expert chain did not converge";
  bool saw_swing_start = false;
  for (const auto& seg : f.segments) {
    const auto& sol = seg.result.solution;
    for (const auto& foot : sol.layout().feet) saw_swing_start |= foot.starts_in_swing;
    const lmtr::RelativeFrame frame = lmtr::RelativeFrame::ofTask(seg.task);
    Eigen::VectorXd tau(lmtr::kTauDim);
    lmtr::encodeSegment(sol, frame, tau);
    const std::vector<double> back = lmtr::decodeSegment(tau, frame, sol.layout());
    EXPECT_LT(maxAbsDiff(back, sol.variables()), 1e-12);
    // Projection onto the initial state barely moves a converged solution, and the decoded guess
    // is as feasible as the solution itself.
    planner::TrajectoryProblem problem(f.model, f.params, seg.task);
    std::vector<double> projected = back;
    lmtr::projectOntoInitialState(problem, &projected);
    EXPECT_LT(maxAbsDiff(projected, sol.variables()), 1e-3);
    EXPECT_LT(problem.maxViolation(projected.data()), 1e-3);
    EXPECT_GT(problem.maxViolation(init::naiveGuess(problem).data()), 1e-2);
    // The goal and the gait the segment implies.
    const planner::Goal g = lmtr::segmentGoal(tau, frame);
    EXPECT_NEAR(g.x, seg.task.goal.x, 1e-3);
    EXPECT_NEAR(g.y, seg.task.goal.y, 1e-3);
    EXPECT_NEAR(lmtr::wrapAngle(g.yaw - seg.task.goal.yaw), 0.0, 1e-3);
    const planner::GaitTiming gait = lmtr::segmentGait(tau, seg.task, seg.task.gait);
    for (int i = 0; i < planner::kNumFeet; ++i)
      EXPECT_NEAR(gait.offsets[static_cast<std::size_t>(i)] * seg.task.horizon, sol.schedule(i).lift_off, 1e-9);
  }
  EXPECT_TRUE(saw_swing_start) << "a later segment should start with feet in swing";
}

TEST(LmtrSegment, FinalStateGoalIsTheSegmentsLastBaseNode) {
  // segmentFinalState: an expert segment meets its own pinned final state, and a solve from it
  // keeps it there.
  const Fixture& f = fixture();
  ASSERT_EQ(f.segments.size(), 3u) << "the expert chain did not converge";
  for (const auto& seg : f.segments) {
    const auto& sol = seg.result.solution;
    const lmtr::RelativeFrame frame = lmtr::RelativeFrame::ofTask(seg.task);
    Eigen::VectorXd tau(lmtr::kTauDim);
    lmtr::encodeSegment(sol, frame, tau);
    planner::Task task = seg.task;
    task.goal = lmtr::segmentFinalState(tau, frame);
    EXPECT_TRUE(task.goal.pin_final_state);
    EXPECT_FALSE(task.goal.stop);
    planner::TrajectoryProblem problem(f.model, f.params, task);
    const auto& L = sol.layout();
    const int last = L.num_base_nodes - 1;
    const std::vector<double>& v = sol.variables();
    const auto at = [&](int var) { return v[static_cast<std::size_t>(L.baseVar(last, var))]; };
    EXPECT_NEAR(task.goal.z, at(planner::base_var::kPos + 2), 1e-12);
    EXPECT_NEAR(task.goal.roll, at(planner::base_var::kEuler), 1e-12);
    EXPECT_NEAR(task.goal.pitch, at(planner::base_var::kEuler + 1), 1e-12);
    for (int d = 0; d < 3; ++d) {
      EXPECT_NEAR(task.goal.linear_velocity[d], at(planner::base_var::kVel + d), 1e-12);
      EXPECT_NEAR(task.goal.euler_rate[d], at(planner::base_var::kEulerRate + d), 1e-12);
    }
    EXPECT_LT(problem.maxViolation(v.data()), 1e-3);
    planner::SolverOptions so;
    so.max_iterations = 100;
    const auto again = planner::solve(problem, v, so);
    const std::vector<double>& w = again.solution.variables();
    EXPECT_NEAR(w[static_cast<std::size_t>(L.baseVar(last, planner::base_var::kVel))], task.goal.linear_velocity.x(), 1e-3);
    EXPECT_NEAR(w[static_cast<std::size_t>(L.baseVar(last, planner::base_var::kEulerRate + 2))], task.goal.euler_rate.z(), 1e-3);
  }
  EXPECT_THROW(lmtr::segmentFinalState(Eigen::VectorXd::Zero(5), lmtr::RelativeFrame{}), std::invalid_argument);
}

TEST(LmtrSegment, TaskVectorIsRobotRelative) {
  const Fixture& f = fixture();
  ASSERT_GE(f.segments.size(), 2u);
  const auto& seg = f.segments[1];
  // The same task moved by (1.3, -0.7) and turned by 0.9 rad about the world origin.
  const double c = std::cos(0.9), s = std::sin(0.9);
  const auto move = [&](const Eigen::Vector3d& p) {
    return Eigen::Vector3d(c * p.x() - s * p.y() + 1.3, s * p.x() + c * p.y() - 0.7, p.z());
  };
  const auto turn = [&](const Eigen::Vector3d& v) { return Eigen::Vector3d(c * v.x() - s * v.y(), s * v.x() + c * v.y(), v.z()); };
  planner::Task moved = seg.task;
  moved.start.position = move(seg.task.start.position);
  moved.start.euler[2] += 0.9;
  moved.start.linear_velocity = turn(seg.task.start.linear_velocity);
  moved.start.angular_velocity = turn(seg.task.start.angular_velocity);
  for (std::size_t i = 0; i < 4; ++i) moved.feet[i].position = move(seg.task.feet[i].position);
  const Eigen::Vector3d g = move(Eigen::Vector3d(seg.gamma.x, seg.gamma.y, 0.0));
  const lmtr::Pose2 gamma_moved{g.x(), g.y(), seg.gamma.yaw + 0.9};
  Eigen::VectorXd x0(27), x1(27);
  lmtr::encodeTask(seg.task, seg.gamma, {}, lmtr::TaskKind::kFlat, x0);
  lmtr::encodeTask(moved, gamma_moved, {}, lmtr::TaskKind::kFlat, x1);
  EXPECT_LT((x0 - x1).cwiseAbs().maxCoeff(), 1e-12);
  // Swing feet have a negative clock, stance feet a non-negative one.
  for (int i = 0; i < 4; ++i)
    EXPECT_EQ(x0[8 + 4 * i + 3] < 0.0, seg.task.feet[static_cast<std::size_t>(i)].phase == planner::FootPhase::kSwing);
}

TEST(LmtrSegment, ShiftedTaskIsValidAndContinuesThePlan) {
  const Fixture& f = fixture();
  ASSERT_FALSE(f.segments.empty());
  const auto& seg = f.segments[0];
  const planner::Task next = lmtr::shiftedTask(seg.result.solution, 0.4, seg.task);
  EXPECT_NO_THROW(next.validate(f.model, f.params));
  const planner::PlanSample s = seg.result.solution.sample(0.4);
  EXPECT_LT((next.start.position - s.base_position).norm(), 1e-12);
  for (int i = 0; i < 4; ++i) {
    const auto& foot = next.feet[static_cast<std::size_t>(i)];
    EXPECT_LT((foot.position - s.foot_position[static_cast<std::size_t>(i)]).norm(), 1e-6);
    EXPECT_EQ(foot.phase == planner::FootPhase::kStance, s.contact[static_cast<std::size_t>(i)]);
  }
  EXPECT_THROW(lmtr::shiftedTask(seg.result.solution, 5.0, seg.task), std::invalid_argument);
}

TEST(LmtrSegment, InitializerConfigurationAndModelErrors) {
  lmtr::InitializerConfig heuristic;
  EXPECT_STREQ(lmtr::makeInitializer(heuristic)->name(), "heuristic");
  lmtr::InitializerConfig missing{"lmtr", "/nonexistent/lmtr_flat.lmtr", lmtr::TaskKind::kFlat};
  try {
    lmtr::makeInitializer(missing);
    FAIL() << "no error for a missing model";
  } catch (const lmtr::ModelError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/lmtr_flat.lmtr"), std::string::npos);
  }
  EXPECT_THROW(lmtr::makeInitializer({"lmtr", "", lmtr::TaskKind::kFlat}), std::invalid_argument);
  EXPECT_THROW(lmtr::makeInitializer({"magic", "", lmtr::TaskKind::kFlat}), std::invalid_argument);
  // A model of the wrong size for the kind.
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
  m.tau_mean = Eigen::VectorXd::Zero(lmtr::kTauDim);
  m.tau_std = Eigen::VectorXd::Ones(lmtr::kTauDim);
  m.lookup_weights = Eigen::VectorXd::Ones(27);
  m.pairs_x = lmtr::RowMatrixXd::Zero(1, 27);
  m.pairs_z = lmtr::RowMatrixXd::Zero(1, 2);
  auto shared = std::make_shared<const lmtr::LmtrModel>(m);
  EXPECT_NO_THROW(lmtr::LmtrInitializer(shared, lmtr::TaskKind::kFlat));
  try {
    lmtr::LmtrInitializer(shared, lmtr::TaskKind::kTerrain);
    FAIL() << "a flat model was accepted for terrain tasks";
  } catch (const lmtr::ModelError& e) {
    EXPECT_NE(std::string(e.what()).find("needs x in R^35"), std::string::npos) << e.what();
  }
}

// Decoded values a regression leaves just off an active bound go onto it; values inside stay.
TEST(LmtrSegment, SnapToNearbyBoundsPutsNearlyActiveVariablesOnTheirBounds) {
  const Fixture& f = fixture();
  ASSERT_FALSE(f.segments.empty());
  planner::TrajectoryProblem problem(f.model, f.params, f.segments[0].task);
  const planner::ProblemLayout& L = *problem.layout();
  std::vector<double> lo(static_cast<std::size_t>(problem.numVariables())), hi(lo.size());
  problem.variableBounds(lo.data(), hi.data());
  std::vector<double> v = f.segments[0].result.solution.variables();
  const auto sw = [&](int foot) { return static_cast<std::size_t>(L.footVar(foot, planner::foot_var::kSwingDuration)); };
  const double range = hi[sw(0)] - lo[sw(0)];
  ASSERT_GT(range, 0.0);
  v[sw(0)] = lo[sw(0)] + 0.01 * range;  // within 2 %: snapped down
  v[sw(1)] = hi[sw(1)] - 0.01 * range;  // snapped up
  v[sw(2)] = lo[sw(2)] + 0.30 * range;  // inside: kept
  const std::vector<double> before = v;
  lmtr::snapToNearbyBounds(problem, 0.02, &v);
  EXPECT_EQ(v[sw(0)], lo[sw(0)]);
  EXPECT_EQ(v[sw(1)], hi[sw(1)]);
  EXPECT_EQ(v[sw(2)], before[sw(2)]);
  for (std::size_t j = 0; j < v.size(); ++j) {
    EXPECT_GE(v[j], std::min(lo[j], before[j]));
    EXPECT_LE(v[j], std::max(hi[j], before[j]));
    if (!(lo[j] > -1e19 && hi[j] < 1e19)) {
      EXPECT_EQ(v[j], before[j]) << "variable " << L.variableName(static_cast<int>(j));
    }
  }
  EXPECT_THROW(lmtr::snapToNearbyBounds(problem, 0.5, &v), std::invalid_argument);
  std::vector<double> shorter(v.begin(), v.end() - 1);
  EXPECT_THROW(lmtr::snapToNearbyBounds(problem, 0.02, &shorter), std::invalid_argument);
}

// prepareWithTau (the bench's --oracle-blend): an expert's own tau in place of the decode gives
// that expert's goal and contact timing, and a guess that is the expert's solution again.
TEST(LmtrSegment, PrepareWithAnExpertsTauGivesBackTheExpertsPlan) {
  const Fixture& f = fixture();
  ASSERT_FALSE(f.segments.empty());
  const lmtr_tools::ExpertSegment& seg = f.segments[0];
  auto init = lmtr::LmtrInitializer::fromFile(std::string(STRIDE_SOURCE_DIR) + "/models/lmtr_flat_v1.lmtr", lmtr::TaskKind::kFlat);
  Eigen::VectorXd tau(lmtr::kTauDim);
  lmtr::encodeSegment(seg.result.solution, lmtr::RelativeFrame::ofTask(seg.task), tau);
  const planner::Task task = init->prepareWithTau({seg.task, seg.gamma, seg.features}, tau);
  EXPECT_EQ(init->tau(), tau);
  planner::TrajectoryProblem problem(f.model, f.params, task);
  ASSERT_EQ(problem.numVariables(), static_cast<int>(seg.result.solution.variables().size()));
  const std::vector<double> guess = init->guess(problem);
  EXPECT_LT(maxAbsDiff(guess, seg.result.solution.variables()), 1e-6);
  EXPECT_LT(problem.maxViolation(guess.data()), 1e-3) << "the expert's plan is feasible for the problem its tau implies";
  EXPECT_THROW(init->prepareWithTau({seg.task, seg.gamma, seg.features}, Eigen::VectorXd::Zero(3)), std::invalid_argument);
  Eigen::VectorXd bad = tau;
  bad[5] = std::nan("");
  EXPECT_THROW(init->prepareWithTau({seg.task, seg.gamma, seg.features}, bad), std::invalid_argument);
}
