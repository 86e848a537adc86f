// LMTR inside the receding horizon: a task that starts mid-gait (the MPC's next task after one
// 2.5 Hz period of a plan tracked exactly, feet in stance and in flight) gets a guess that meets
// the initial state exactly, keeps the base acceleration continuous, schedules no flight phase,
// and is far closer to feasible than the raw decoded segment on the same problem. Also the gait
// repair on a hand-made schedule with a flight phase.

#include <stride/lmtr/mpc_adapter.hpp>
#include <stride/planner/robot_model.hpp>
#include <stride/robot/robot_description.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <string>

using namespace stride;

namespace {

std::map<std::string, double> groupViolations(const planner::TrajectoryProblem& p, const std::vector<double>& x) {
  std::vector<double> g(static_cast<std::size_t>(p.numConstraints())), lo(g.size()), hi(g.size());
  p.constraints(x.data(), g.data());
  p.constraintBounds(lo.data(), hi.data());
  std::map<std::string, double> out;
  for (const auto& grp : p.rowGroups()) {
    double worst = 0.0;
    for (int r = grp.begin; r < grp.begin + grp.count; ++r) {
      const auto u = static_cast<std::size_t>(r);
      worst = std::max({worst, lo[u] - g[u], g[u] - hi[u]});
    }
    out[grp.name] = worst;
  }
  return out;
}

double worstOf(const std::map<std::string, double>& v) {
  double w = 0.0;
  for (const auto& [name, value] : v) w = std::max(w, value);
  return w;
}

// Minimum number of feet on the ground over the horizon of a guess (sampled every 10 ms).
int minFeetOnGround(const planner::TrajectoryProblem& p, const std::vector<double>& x) {
  const planner::Solution s(p.layout(), x);
  int least = 4;
  for (double t = 0.0; t <= p.layout()->horizon; t += 0.01) {
    const planner::PlanSample ps = s.sample(t);
    least = std::min(least, static_cast<int>(std::count(ps.contact.begin(), ps.contact.end(), true)));
  }
  return least;
}

}  // namespace

TEST(LmtrMpcGuess, MidGaitGuessMeetsTheInitialStateAndIsNearFeasible) {
  const robot::RobotDescription robot = robot::RobotDescription::fromUrdfFile(robot::RobotDescription::defaultUrdfPath());
  const planner::PlannerModel pm = planner::makePlannerModel(robot);
  planner::PlannerParams params;
  params.w_base_height = 10.0;
  params.w_base_attitude = 10.0;
  const std::string model = std::string(STRIDE_SOURCE_DIR) + "/models/lmtr_flat_v1.lmtr";
  mpc::MpcConfig cfg;
  cfg.gait.horizon = 1.2;
  cfg.gait.timing.duty_factor = 0.75;
  cfg.gait.timing.cycle_factor = 1.0 / 3.0;
  cfg.limits.max_distance = 0.84;
  cfg.solver.max_iterations = 30;
  auto adapter = std::make_unique<lmtr::LmtrCycleInitializer>(lmtr::LmtrInitializer::fromFile(model, lmtr::TaskKind::kFlat), 0.8);
  lmtr::LmtrCycleInitializer* lmtr_cycle = adapter.get();
  mpc::MpcController controller(robot, pm, params, cfg, std::move(adapter));
  auto terrain = std::make_shared<terrain::FlatTerrain>(0.0);
  const planner::Task stand = planner::standingTask(pm, terrain, 0.0, 0.0, 0.0);
  mpc::Measurement now = mpc::measurementAtTaskStart(stand);
  const mpc::UserGoal goal{4.0, 0.0, 0.0};
  // Two cycles of the 2.5 Hz MPC from standing, tracked exactly: the third starts mid-gait.
  std::shared_ptr<const mpc::MpcPlan> plan;
  for (int k = 0; k < 2; ++k) {
    if (plan) now = mpc::measurementOnPlan(*plan, 0.4 * k);
    mpc::CycleReport report;
    auto next = controller.cycle(k, 0.4 * (k + 1), now, nullptr, goal, terrain, plan.get(), &report);
    ASSERT_TRUE(next) << "cycle " << k << ": " << report.reason;
    plan = next;
  }
  const double t_k = 0.8, t_next = 1.2;
  now = mpc::measurementOnPlan(*plan, t_k);
  const planner::BaseState predicted = mpc::predictBase(*plan, t_next, now, cfg.alpha);
  const planner::Goal g = mpc::segmentGoal(predicted, goal, cfg.limits, nullptr);
  const planner::Task task = mpc::nextTask(plan.get(), t_next, now, predicted, g, terrain, cfg.gait, pm, params);
  bool mid_gait = false;
  for (const auto& f : task.feet) mid_gait = mid_gait || f.phase == planner::FootPhase::kSwing || f.time_in_phase > 0.0;
  ASSERT_TRUE(mid_gait);

  const planner::Task prepared = lmtr_cycle->prepare(task, goal);
  planner::TrajectoryProblem problem(pm, params, prepared);
  const std::vector<double> x = lmtr_cycle->guess(problem, plan.get(), t_next);
  // The raw decoded segment on the same problem (the guess before this fix).
  auto raw_init = lmtr::LmtrInitializer::fromFile(model, lmtr::TaskKind::kFlat);
  lmtr::InitializerInput in{task, lmtr_cycle->lastGamma(), {}};
  raw_init->prepare(in);
  const std::vector<double> raw = raw_init->guess(problem);

  const auto v = groupViolations(problem, x), v_raw = groupViolations(problem, raw);
  for (const auto& [name, value] : v) std::printf("  %-30s guess %.3g   raw decoded %.3g\n", name.c_str(), value, v_raw.at(name));
  EXPECT_LT(v.at("initial_base"), 1e-9);
  EXPECT_LT(v.at("initial_feet"), 1e-9);
  EXPECT_LT(v.at("base_acceleration_continuity"), 1.0);  // m/s^2 (raw: several)
  EXPECT_LT(v.at("base_acceleration_continuity"), 0.25 * v_raw.at("base_acceleration_continuity"));
  EXPECT_LT(worstOf(v), 0.5 * worstOf(v_raw));
  EXPECT_GE(minFeetOnGround(problem, x), 2) << "the guess schedules a flight phase";
}

TEST(LmtrMpcGuess, GaitRepairRemovesAFlightPhase) {
  const planner::PlannerModel pm =
      planner::makePlannerModel(robot::RobotDescription::fromUrdfFile(robot::RobotDescription::defaultUrdfPath()));
  planner::Task task = planner::standingTask(pm, std::make_shared<terrain::FlatTerrain>(0.0), 0.0, 0.0, 0.0);
  task.horizon = 1.2;
  task.gait.duty_factor = 0.75;
  task.gait.cycle_factor = 1.0 / 3.0;  // 0.2 s swings
  // LF and RH in flight until 0.1 s; RF and LH lift at 0.05 s: all four in the air in between.
  for (int i : {0, 3}) {
    auto& f = task.feet[static_cast<std::size_t>(i)];
    f.phase = planner::FootPhase::kSwing;
    f.swing_duration = 0.2;
    f.time_in_phase = 0.1;
  }
  task.gait.offsets = {0.6, 0.05 / 1.2, 0.05 / 1.2, 0.6};
  EXPECT_EQ(lmtr::repairGaitOverlaps(&task, 0.05), 2);
  EXPECT_NEAR(task.gait.offsets[1] * 1.2, 0.15, 1e-9);  // touchdown 0.1 + 0.05 double support
  EXPECT_NEAR(task.gait.offsets[2] * 1.2, 0.15, 1e-9);
  EXPECT_NEAR(task.gait.offsets[0], 0.6, 1e-12);  // LF/RH lift at 0.72 s, after RF/LH landed at 0.35 s
  EXPECT_NEAR(task.gait.offsets[3], 0.6, 1e-12);
  EXPECT_EQ(lmtr::repairGaitOverlaps(&task, 0.05), 0) << "a repaired schedule stays as it is";
}

// The runtime's MPC loop (the gait lmtr preset: 2.5 Hz, 1.2 s horizon, 30 iterations, duty 0.75
// over 0.8 s cycles) with the runtime's flat model (v2), the plan tracked exactly (the paper's numerical
// trials): every cycle hands over a plan, the robot covers 3.5 m in 8 s and the plans reach
// 0.7 m/s. (Before the receding-horizon guess: 2 of 9 cycles accepted, then no plan.)
TEST(LmtrMpcGuess, NominalMpcLoopWalksFourMetresAtSpeed) {
  const robot::RobotDescription robot = robot::RobotDescription::fromUrdfFile(robot::RobotDescription::defaultUrdfPath());
  const planner::PlannerModel pm = planner::makePlannerModel(robot);
  planner::PlannerParams params;
  params.w_base_height = 10.0;
  params.w_base_attitude = 10.0;
  mpc::MpcConfig cfg;
  cfg.gait.horizon = 1.2;
  cfg.gait.timing.duty_factor = 0.75;
  cfg.gait.timing.cycle_factor = 1.0 / 3.0;
  cfg.limits.max_distance = 0.7 * 1.2;
  cfg.solver.max_iterations = 30;
  mpc::MpcController controller(
      robot, pm, params, cfg,
      std::make_unique<lmtr::LmtrCycleInitializer>(lmtr::LmtrInitializer::fromFile(
          std::string(STRIDE_SOURCE_DIR) + "/models/lmtr_flat_v2.lmtr", lmtr::TaskKind::kFlat)));
  auto terrain = std::make_shared<terrain::FlatTerrain>(0.0);
  const planner::Task stand = planner::standingTask(pm, terrain, 0.0, 0.0, 0.0);
  mpc::Measurement now = mpc::measurementAtTaskStart(stand);
  std::shared_ptr<const mpc::MpcPlan> plan;
  int accepted = 0;
  double max_vx = 0.0;
  const double period = 0.4;
  for (int k = 0; k < 20; ++k) {
    if (plan) now = mpc::measurementOnPlan(*plan, k * period);
    mpc::CycleReport report;
    auto next = controller.cycle(k, (k + 1) * period, now, nullptr, mpc::UserGoal{4.0, 0.0, 0.0}, terrain, plan.get(), &report);
    if (!next) {
      ADD_FAILURE() << "cycle " << k << " rejected: " << report.reason;
      ASSERT_TRUE(plan && plan->covers((k + 2) * period)) << "no plan left";
      continue;
    }
    ++accepted;
    plan = next;
    for (double t = 0.0; t <= period; t += 0.02) max_vx = std::max(max_vx, plan->sample(plan->t0 + t).base_linear_velocity.x());
  }
  const double x_end = plan->sample(plan->t0 + period).base_position.x();
  std::printf("nominal LMTR MPC: %d/20 cycles accepted, x %.2f m after 8 s, planned vx max %.2f m/s\n", accepted, x_end, max_vx);
  EXPECT_EQ(accepted, 20);
  EXPECT_GT(x_end, 3.5);
  EXPECT_GE(max_vx, 0.7);
}
