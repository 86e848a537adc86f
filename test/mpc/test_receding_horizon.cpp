// The receding-horizon loop without threads: plan, follow it perfectly for one cycle, predict,
// build the next constant-size task (feet mid-swing keep their swing), warm it with the heuristic
// and solve again, several cycles in a row.
#include <stride/init/naive_guess.hpp>
#include <stride/mpc/mpc_controller.hpp>
#include <stride/planner/robot_model.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>

using namespace stride;
using planner::Vec3;

namespace {

struct Fixture {
  robot::RobotDescription robot = robot::RobotDescription::fromUrdfFile(robot::RobotDescription::defaultUrdfPath());
  planner::PlannerModel model = planner::makePlannerModel(robot);
  planner::PlannerParams params;
  terrain::TerrainPtr flat = std::make_shared<terrain::FlatTerrain>(0.0);
  mpc::GaitConfig gait;  // trot-like defaults, 1.2 s
  planner::SolverOptions options;
  Fixture() { options.max_iterations = 200; }
};

mpc::MpcPlan solved(const planner::TrajectoryProblem& problem, const planner::SolveResult& r, double t0, int64_t cycle) {
  mpc::MpcPlan p;
  p.t0 = t0;
  p.cycle = cycle;
  p.solution = r.solution;
  p.touchdown_speed = mpc::touchdownSpeeds(r.solution);
  p.start_feet = problem.task().feet;
  return p;
}

constexpr double kGoalAheadM = 2.0;

// The first plan from standing on flat ground towards a goal kGoalAheadM ahead, and the foot that
// lifts off first in it; false (with why) when the solve does not converge.
bool firstPlanFromStanding(const Fixture& fx, mpc::MpcPlan* plan, int* first_foot, std::string* why) {
  const planner::Task start_task = planner::standingTask(fx.model, fx.flat, 0.0, 0.0, 0.0);
  const mpc::Measurement m = mpc::measurementAtTaskStart(start_task);
  bool clamped = false;
  const planner::Goal goal = mpc::segmentGoal(m.com, mpc::UserGoal{kGoalAheadM, 0.0, 0.0}, mpc::SegmentLimits{}, &clamped);
  const planner::Task task = mpc::nextTask(nullptr, 0.0, m, m.com, goal, fx.flat, fx.gait, fx.model, fx.params);
  planner::TrajectoryProblem problem(fx.model, fx.params, task);
  const planner::SolveResult r = planner::solve(problem, init::naiveGuess(problem), fx.options);
  if (!r.stats.converged) {
    *why = r.stats.status;
    return false;
  }
  *plan = solved(problem, r, 0.0, 0);
  *first_foot = 0;
  for (int i = 1; i < 4; ++i)
    if (plan->solution.schedule(i).lift_off < plan->solution.schedule(*first_foot).lift_off) *first_foot = i;
  return true;
}

}  // namespace

TEST(RecedingHorizon, CyclesReuseThePreviousPlanAndConverge) {
  Fixture fx;
  const planner::Task start_task = planner::standingTask(fx.model, fx.flat, 0.0, 0.0, 0.0);
  mpc::Measurement m = mpc::measurementAtTaskStart(start_task);
  const mpc::UserGoal user_goal{2.0, 0.0, 0.0};
  bool clamped = false;
  planner::Goal goal = mpc::segmentGoal(m.com, user_goal, mpc::SegmentLimits{}, &clamped);
  EXPECT_TRUE(clamped);
  EXPECT_NEAR(goal.x, 0.6, 1e-12);
  EXPECT_FALSE(goal.stop);

  planner::Task task = mpc::nextTask(nullptr, 0.0, m, m.com, goal, fx.flat, fx.gait, fx.model, fx.params);
  auto problem = std::make_unique<planner::TrajectoryProblem>(fx.model, fx.params, task);
  planner::SolveResult r = planner::solve(*problem, init::naiveGuess(*problem), fx.options);
  ASSERT_TRUE(r.stats.converged) << r.stats.status << " " << r.stats.final_inf_pr << " in " << r.stats.worst_group;
  mpc::MpcPlan plan = solved(*problem, r, 0.0, 0);

  const double period = 0.1;
  int swings_in_flight = 0;
  // Four cycles: from the second on, feet start mid-swing. Longer chains run in the SIL tests.
  for (int cycle = 1; cycle <= 4; ++cycle) {
    const double t_next = cycle * period;
    const mpc::Measurement now = mpc::measurementOnPlan(plan, t_next - 0.5 * period);
    const planner::BaseState predicted = mpc::predictBase(plan, t_next, now, mpc::PredictionGains{});
    // Perfect tracking: the prediction is the plan itself.
    EXPECT_LT((predicted.position - plan.sample(t_next).base_position).norm(), 1e-9);
    goal = mpc::segmentGoal(predicted, user_goal, mpc::SegmentLimits{}, &clamped);
    task = mpc::nextTask(&plan, t_next, now, predicted, goal, fx.flat, fx.gait, fx.model, fx.params);
    for (const auto& f : task.feet) swings_in_flight += f.phase == planner::FootPhase::kSwing;
    problem = std::make_unique<planner::TrajectoryProblem>(fx.model, fx.params, task);
    const std::vector<double> heuristic = mpc::heuristicGuess(*problem, &plan, t_next);
    const std::vector<double> naive = init::naiveGuess(*problem);
    std::string group_h, group_n;
    const double viol_h = problem->maxViolation(heuristic.data(), &group_h), viol_n = problem->maxViolation(naive.data(), &group_n);
    // Reusing the previous plan starts closer to feasibility than the naive guess.
    EXPECT_LT(viol_h, viol_n) << "cycle " << cycle << ": heuristic worst " << group_h << ", naive worst " << group_n;
    r = planner::solve(*problem, heuristic, fx.options);
    std::printf("cycle %d: guess violation heuristic %.3g naive %.3g; solved in %d iterations (%s, inf_pr %.2g, %.1f ms)\n",
                cycle, viol_h, viol_n, r.stats.iterations, r.stats.status.c_str(), r.stats.final_inf_pr, r.stats.solve_ms);
    ASSERT_TRUE(r.stats.converged) << "cycle " << cycle << ": " << r.stats.status << " worst " << r.stats.worst_group;
    plan = solved(*problem, r, t_next, cycle);
    // The new plan starts where the predicted state is.
    EXPECT_LT((plan.sample(t_next).base_position - predicted.position).norm(), 1e-3);
  }
  EXPECT_GT(swings_in_flight, 0) << "some cycle started with a foot mid-swing";
  EXPECT_GT(plan.sample(plan.endTime()).base_position.x(), 0.3) << "the plan moves towards the goal";
}

// GaitConfig::clock_lift_offs: the next task's lift-offs go back to the gait clock (here the
// first plan's start), by at most the duration window; off, they continue the plan's own.
TEST(RecedingHorizon, TheGaitClockPullsLiftOffsBackByAtMostTheDurationWindow) {
  Fixture fx;
  mpc::MpcPlan plan;
  int first_foot = 0;
  std::string why;
  ASSERT_TRUE(firstPlanFromStanding(fx, &plan, &first_foot, &why)) << why;
  const mpc::UserGoal user_goal{kGoalAheadM, 0.0, 0.0};
  bool clamped = false;
  const double T = fx.gait.horizon, cycle = (1.0 - fx.gait.timing.cycle_factor) * T;
  const double stance = fx.gait.timing.duty_factor * cycle, w = fx.params.duration_window;
  // At 0.7 s the first pair has landed (stance 2) and the second is in the air (lift-off 0.6 s).
  const double t_next = 0.7;
  const mpc::Measurement now = mpc::measurementOnPlan(plan, t_next - 0.05);
  const planner::BaseState predicted = mpc::predictBase(plan, t_next, now, mpc::PredictionGains{});
  const planner::Goal goal = mpc::segmentGoal(predicted, user_goal, mpc::SegmentLimits{}, &clamped);
  const planner::Task off = mpc::nextTask(&plan, t_next, now, predicted, goal, fx.flat, fx.gait, fx.model, fx.params);
  for (const double shift : {0.0, 0.05, 0.25}) {
    mpc::GaitConfig clock = fx.gait;
    clock.clock_lift_offs = true;
    clock.clock_origin = shift;
    const planner::Task on = mpc::nextTask(&plan, t_next, now, predicted, goal, fx.flat, clock, fx.model, fx.params);
    int checked = 0, on_clock = 0;
    for (int i = 0; i < 4; ++i) {
      const planner::FootSchedule s = plan.solution.schedule(i);
      // The foot's next lift-off after this task's start: one stance after its (planned) landing.
      const double landing = s.touchdown;
      const double plain = landing + stance - t_next;
      const double lo = std::max(landing - t_next, 0.0) + fx.params.min_stance;  // at least a short stance from now
      EXPECT_NEAR(off.gait.offsets[static_cast<size_t>(i)] * T, std::max(plain, lo), 1e-9) << "foot " << i << ": off, one stance after landing";
      // Clock lift-offs of foot i: shift + offset_i T + k cycle; the nearest to the plain one.
      const double phase = shift + fx.gait.timing.offsets[static_cast<size_t>(i)] * T;
      const double nearest = phase + std::round((landing + stance - phase) / cycle) * cycle;
      const double pull = std::clamp(nearest - (landing + stance), -w, w);
      EXPECT_NEAR(on.gait.offsets[static_cast<size_t>(i)] * T, std::max(plain + pull, lo), 1e-9) << "foot " << i << " shift " << shift;
      if (shift == 0.25 && std::abs(pull) == w && plain + pull > lo) ++checked;
      if (shift == 0.0 && std::abs(nearest - (landing + stance)) <= w && nearest - t_next > lo) {
        EXPECT_NEAR(on.gait.offsets[static_cast<size_t>(i)] * T + t_next, nearest, 1e-9) << "foot " << i << " back on the clock";
        ++on_clock;
      }
    }
    if (shift == 0.25) {
      EXPECT_GT(checked, 0) << "a pull larger than the window is cut to it";
    }
    if (shift == 0.0) {
      EXPECT_GE(on_clock, 2);
    }
  }
}

// A swing that began just before the next plan's start (here 1 us: a lift-off at its lower bound
// lands on the period) is planned again from its stance: as a fixed swing it was one cubic from
// the foot at rest on the ground to its landing, and the foot was dragged without lifting.
TEST(RecedingHorizon, ASwingThatHasJustBegunIsPlannedAgainAndLifts) {
  Fixture fx;
  mpc::MpcPlan plan;
  int foot = 0;
  std::string why;
  ASSERT_TRUE(firstPlanFromStanding(fx, &plan, &foot, &why)) << why;
  const planner::FootSchedule first = plan.solution.schedule(foot);
  const double t_next = first.lift_off + 1e-6;
  const mpc::Measurement now = mpc::measurementOnPlan(plan, t_next - 0.05);
  const planner::BaseState predicted = mpc::predictBase(plan, t_next, now, mpc::PredictionGains{});
  bool clamped = false;
  const planner::Goal goal = mpc::segmentGoal(predicted, mpc::UserGoal{kGoalAheadM, 0.0, 0.0}, mpc::SegmentLimits{}, &clamped);
  const planner::Task task = mpc::nextTask(&plan, t_next, now, predicted, goal, fx.flat, fx.gait, fx.model, fx.params);
  EXPECT_EQ(task.feet[static_cast<size_t>(foot)].phase, planner::FootPhase::kStance) << "foot " << foot;
  const auto problem = std::make_unique<planner::TrajectoryProblem>(fx.model, fx.params, task);
  const planner::SolveResult r2 = planner::solve(*problem, mpc::heuristicGuess(*problem, &plan, t_next), fx.options);
  ASSERT_TRUE(r2.stats.converged) << r2.stats.status << " worst " << r2.stats.worst_group;
  const planner::FootSchedule again = r2.solution.schedule(foot);
  EXPECT_LE(again.lift_off, fx.params.lift_off_margin + 0.05) << "it lifts off at once";
  double apex = 0.0;
  for (double t = again.lift_off; t <= again.touchdown; t += 0.01) apex = std::max(apex, r2.solution.sample(t).foot_position[static_cast<size_t>(foot)].z());
  std::printf("foot %d: lift-off %.3f s after the plan start, apex %.3f m\n", foot, again.lift_off, apex);
  EXPECT_GT(apex, task.feet[static_cast<size_t>(foot)].position.z() + 0.04) << "the swing lifts the foot";
}

TEST(RecedingHorizon, SegmentGoalLimitsSidestepsAndTurnsInTheBodyFrame) {
  mpc::SegmentLimits lim;
  lim.max_distance = 0.42;  // the trot: 0.35 m/s over 1.2 s
  planner::BaseState start;
  bool clamped = false;
  // Straight ahead: the forward limit, heading kept, in motion at the end.
  planner::Goal g = mpc::segmentGoal(start, mpc::UserGoal{3.0, 0.0, 0.0}, lim, &clamped);
  EXPECT_TRUE(clamped);
  EXPECT_FALSE(g.stop);
  EXPECT_NEAR(g.x, 0.42, 1e-12);
  EXPECT_NEAR(g.yaw, 0.0, 1e-12);
  // Sideways without a turn: the lateral limit (half the forward one by default).
  g = mpc::segmentGoal(start, mpc::UserGoal{0.0, 1.0, 0.0}, lim, &clamped);
  EXPECT_NEAR(g.y, lim.lateral(), 1e-12);
  EXPECT_NEAR(lim.lateral(), 0.21, 1e-12);
  // Backward: half the forward step by default.
  g = mpc::segmentGoal(start, mpc::UserGoal{-3.0, 0.0, 0.0}, lim, &clamped);
  EXPECT_NEAR(g.x, -lim.backward_fraction * 0.42, 1e-12);
  // The same sidestep in a robot that faces +y is forward motion.
  start.euler[2] = M_PI / 2;
  g = mpc::segmentGoal(start, mpc::UserGoal{0.0, 1.0, M_PI / 2}, lim, &clamped);
  EXPECT_NEAR(g.y, 0.42, 1e-12);
  EXPECT_NEAR(g.x, 0.0, 1e-12);
  // Sideways with a 90 degree turn: yaw clamped, the step shrunk by the turn's share and inside
  // the ellipse in the heading halfway through the turn.
  start.euler[2] = 0.0;
  g = mpc::segmentGoal(start, mpc::UserGoal{0.0, 1.0, M_PI / 2}, lim, &clamped);
  EXPECT_TRUE(clamped);
  EXPECT_NEAR(g.yaw, lim.max_yaw, 1e-12);
  const double mid = 0.5 * g.yaw, f = std::cos(mid) * g.x + std::sin(mid) * g.y, l = -std::sin(mid) * g.x + std::cos(mid) * g.y;
  EXPECT_NEAR(std::hypot(f / lim.max_distance, l / lim.lateral()), std::sqrt(1.0 - lim.turn_share), 1e-9);
  EXPECT_NEAR(std::atan2(g.y, g.x), M_PI / 2, 1e-12) << "towards the goal";
  // Yaw wraps: from 170 to -170 degrees is a 20 degree turn, not 340.
  start.euler[2] = 170.0 * M_PI / 180.0;
  g = mpc::segmentGoal(start, mpc::UserGoal{0.0, 0.0, -170.0 * M_PI / 180.0}, lim, &clamped);
  EXPECT_FALSE(clamped);
  EXPECT_TRUE(g.stop);
  EXPECT_NEAR(g.yaw, 190.0 * M_PI / 180.0, 1e-12);
  // Unusable limits are named.
  lim.max_yaw = 0.0;
  EXPECT_THROW(mpc::segmentGoal(start, mpc::UserGoal{}, lim, nullptr), std::invalid_argument);
}

TEST(RecedingHorizon, PredictionBlendsPlanAndMeasuredError) {
  Fixture fx;
  planner::Task task = planner::standingTask(fx.model, fx.flat, 0.0, 0.0, 0.0);
  task.goal.x = 0.3;
  planner::TrajectoryProblem problem(fx.model, fx.params, task);
  const planner::SolveResult r = planner::solve(problem, init::naiveGuess(problem), fx.options);
  ASSERT_TRUE(r.stats.converged);
  const mpc::MpcPlan plan = solved(problem, r, 10.0, 0);
  mpc::Measurement now = mpc::measurementOnPlan(plan, 10.2);
  now.com.position += Vec3(0.02, -0.01, 0.005);
  now.com.euler[2] += 0.05;
  mpc::PredictionGains zero{0, 0, 0, 0}, one{1, 1, 1, 1};
  const auto p0 = mpc::predictBase(plan, 10.3, now, zero), p1 = mpc::predictBase(plan, 10.3, now, one);
  EXPECT_LT((p0.position - plan.sample(10.3).base_position).norm(), 1e-12);
  EXPECT_LT((p1.position - plan.sample(10.3).base_position - Vec3(0.02, -0.01, 0.005)).norm(), 1e-12);
  EXPECT_NEAR(p1.euler[2] - plan.sample(10.3).base_euler[2], 0.05, 1e-12);
}

TEST(RecedingHorizon, ReferenceIsTheBaseOriginWithConsistentDerivatives) {
  Fixture fx;
  planner::Task task = planner::standingTask(fx.model, fx.flat, 0.0, 0.0, 0.0);
  task.goal.x = 0.3;
  task.goal.yaw = 0.3;
  planner::TrajectoryProblem problem(fx.model, fx.params, task);
  const planner::SolveResult r = planner::solve(problem, init::naiveGuess(problem), fx.options);
  ASSERT_TRUE(r.stats.converged);
  const mpc::MpcPlan plan = solved(problem, r, 0.0, 0);
  const double h = 1e-5;
  double worst_v = 0, worst_a = 0, worst_w = 0;
  for (double t = 0.1234; t < 1.1; t += 0.0731) {  // off the nodes (acceleration is continuous only to the solver tolerance there)
    const auto a = mpc::toReference(plan, t - h, fx.model), b = mpc::toReference(plan, t + h, fx.model),
               c = mpc::toReference(plan, t, fx.model);
    worst_v = std::max(worst_v, ((b.base_pos - a.base_pos) / (2 * h) - c.base_lin_vel).norm());
    worst_a = std::max(worst_a, ((b.base_lin_vel - a.base_lin_vel) / (2 * h) - c.base_lin_acc).norm());
    // Angular velocity from the quaternion's rate: dq/dt = 0.5 w q (world w).
    const Eigen::Quaterniond dq = b.base_quat * a.base_quat.conjugate();
    const Eigen::AngleAxisd aa(dq);
    worst_w = std::max(worst_w, (aa.angle() / (2 * h) * aa.axis() - c.base_ang_vel).norm());
    // The base origin sits com_base below the planner's CoM point.
    const planner::PlanSample s = plan.sample(t);
    EXPECT_LT((c.base_pos + c.base_quat * fx.model.com_base - s.base_position).norm(), 1e-12);
  }
  EXPECT_LT(worst_v, 1e-6);
  EXPECT_LT(worst_a, 1e-4);
  EXPECT_LT(worst_w, 1e-6);
}

namespace {
// Measurements that drift away from the plan, a little more at every iteration.
class DriftingSource final : public mpc::MeasurementSource {
 public:
  DriftingSource(const mpc::MpcPlan& plan, double t) : plan_(plan), t_(t) {}
  bool measurementForIteration(int iteration, mpc::Measurement* m) override {
    *m = mpc::measurementOnPlan(plan_, t_ + 0.001 * iteration);
    m->com.position += Vec3(0.002 * (iteration + 1), -0.001 * (iteration + 1), 0.0);
    ++calls;
    return true;
  }
  int calls = 0;

 private:
  const mpc::MpcPlan& plan_;
  double t_;
};
}  // namespace

TEST(MpcController, InitialStateTargetIsRefreshedDuringTheSolveAndThePlanStartsThere) {
  Fixture fx;
  mpc::MpcConfig cfg;
  cfg.solver.max_iterations = 100;
  cfg.alpha = mpc::PredictionGains{1, 1, 1, 1};
  mpc::MpcController mpc(fx.robot, fx.model, fx.params, cfg, std::make_unique<mpc::RecedingHeuristic>());
  const planner::Task start = planner::standingTask(fx.model, fx.flat, 0.0, 0.0, 0.0);
  mpc::Measurement m = mpc::measurementAtTaskStart(start);
  mpc::CycleReport rep;
  const auto first = mpc.cycle(0, 0.0, m, nullptr, mpc::UserGoal{1.0, 0.0, 0.0}, fx.flat, nullptr, &rep);
  ASSERT_TRUE(first) << rep.reason;
  EXPECT_TRUE(rep.goal_clamped);

  const double t_next = 0.1;
  const mpc::Measurement now = mpc::measurementOnPlan(*first, 0.05);
  DriftingSource drift(*first, 0.05);
  const auto second = mpc.cycle(1, t_next, now, &drift, mpc::UserGoal{1.0, 0.0, 0.0}, fx.flat, first.get(), &rep);
  ASSERT_TRUE(second) << rep.reason;
  std::printf("target refreshed %d times over %d iterations; first (%.4f %.4f) last (%.4f %.4f)\n", rep.target_updates,
              rep.stats.iterations, rep.first_target.position.x(), rep.first_target.position.y(),
              rep.last_target.position.x(), rep.last_target.position.y());
  EXPECT_GT(rep.target_updates, 3);
  EXPECT_GT((rep.last_target.position - rep.first_target.position).norm(), 0.005) << "the target moved during the solve";
  const Vec3 start_pos = second->sample(t_next).base_position;
  EXPECT_LT((start_pos - rep.last_target.position).norm(), 1e-3) << "the plan starts at the last refreshed state";
  EXPECT_GT((start_pos - rep.first_target.position).norm(), 0.004) << "not at the first one";
}

TEST(MpcController, AFailedCycleSaysWhyAndReturnsNoPlan) {
  Fixture fx;
  mpc::MpcConfig cfg;
  cfg.solver.max_iterations = 1;  // cannot converge in one iteration from a naive guess
  cfg.first_cycle_max_iterations = 1;
  mpc::MpcController mpc(fx.robot, fx.model, fx.params, cfg, std::make_unique<mpc::RecedingHeuristic>());
  const planner::Task start = planner::standingTask(fx.model, fx.flat, 0.0, 0.0, 0.0);
  mpc::Measurement m = mpc::measurementAtTaskStart(start);
  mpc::CycleReport rep;
  EXPECT_EQ(mpc.cycle(0, 0.0, m, nullptr, mpc::UserGoal{1.0, 0.0, 0.0}, fx.flat, nullptr, &rep), nullptr);
  EXPECT_FALSE(rep.accepted);
  EXPECT_NE(rep.reason.find("violation"), std::string::npos) << rep.reason;
  m.com.position.z() = NAN;
  EXPECT_EQ(mpc.cycle(1, 0.0, m, nullptr, mpc::UserGoal{1.0, 0.0, 0.0}, fx.flat, nullptr, &rep), nullptr);
  EXPECT_NE(rep.reason.find("task:"), std::string::npos) << rep.reason;
  // A robot lying on its side is not planned for.
  m.com = start.start;
  m.com.euler.x() = 1.2;
  EXPECT_EQ(mpc.cycle(2, 0.0, m, nullptr, mpc::UserGoal{1.0, 0.0, 0.0}, fx.flat, nullptr, &rep), nullptr);
  EXPECT_NE(rep.reason.find("robot down"), std::string::npos) << rep.reason;
  EXPECT_EQ(rep.stats.iterations, 0) << "no solve was started";
}

// A swing in flight keeps the path it was planned with (mpc::FlightSwing): the two Hermite
// pieces reproduce the planner's swing exactly, their derivatives are consistent, and the check
// that decides where they replace the planner's one-cubic stand-in sees a step under the swing.
TEST(FlightSwing, ReproducesThePlannedSwingWithConsistentDerivatives) {
  Fixture fx;
  const planner::Task start_task = planner::standingTask(fx.model, fx.flat, 0.0, 0.0, 0.0);
  const mpc::Measurement m = mpc::measurementAtTaskStart(start_task);
  bool clamped = false;
  const planner::Goal goal = mpc::segmentGoal(m.com, mpc::UserGoal{2.0, 0.0, 0.0}, mpc::SegmentLimits{}, &clamped);
  const planner::Task task = mpc::nextTask(nullptr, 0.0, m, m.com, goal, fx.flat, fx.gait, fx.model, fx.params);
  planner::TrajectoryProblem problem(fx.model, fx.params, task);
  const planner::SolveResult r = planner::solve(problem, init::naiveGuess(problem), fx.options);
  ASSERT_TRUE(r.stats.converged);
  const mpc::MpcPlan plan = solved(problem, r, 5.0, 0);
  int checked = 0;
  for (int i = 0; i < mpc::kNumFeet; ++i) {
    const planner::FootSchedule s = plan.solution.schedule(i);
    EXPECT_FALSE(mpc::swingInFlight(plan, i, 5.0 + s.lift_off - 0.01).valid) << "stance before lift-off";
    for (double u : {0.1, 0.35, 0.65, 0.8, 0.97}) {  // not at the apex: the acceleration jumps there
      const double t = 5.0 + s.lift_off + u * (s.touchdown - s.lift_off);
      const mpc::FlightSwing f = mpc::swingInFlight(plan, i, t);
      ASSERT_TRUE(f.valid) << "foot " << i << " at u " << u;
      Vec3 p, v, a, pp, vp, ap, pm, vm, am;
      f.sample(t, &p, &v, &a);
      const planner::PlanSample ps = plan.sample(t);
      EXPECT_LT((p - ps.foot_position[static_cast<size_t>(i)]).norm(), 1e-9);
      EXPECT_LT((v - ps.foot_velocity[static_cast<size_t>(i)]).norm(), 1e-8);
      EXPECT_LT((a - ps.foot_acceleration[static_cast<size_t>(i)]).norm(), 1e-6);
      const double h = 1e-6;
      f.sample(t + h, &pp, &vp, &ap);
      f.sample(t - h, &pm, &vm, &am);
      EXPECT_LT((v - (pp - pm) / (2 * h)).norm(), 1e-6);
      EXPECT_LT((a - (vp - vm) / (2 * h)).norm(), 1e-4);
      ++checked;
    }
    const mpc::FlightSwing f = mpc::swingInFlight(plan, i, 5.0 + 0.5 * (s.lift_off + s.touchdown));
    EXPECT_FALSE(mpc::unevenUnder(f, *fx.flat, fx.model.foot_radius));
    terrain::Box box;  // a 0.2 m step whose edge lies under the middle of the swing
    const double edge = 0.5 * (f.p_lift.x() + f.p_touch.x());
    box.center = Eigen::Vector3d(edge + 1.0, 0.0, 0.1);
    box.size = Eigen::Vector3d(2.0, 4.0, 0.2);
    const terrain::BoxTerrain step(0.0, {box});
    EXPECT_TRUE(mpc::unevenUnder(f, step, fx.model.foot_radius));
  }
  EXPECT_EQ(checked, 4 * 5);
}

// A plan with a swing in flight samples that swing's path until its touchdown, its own solution
// after it.
TEST(FlightSwing, APlanSamplesTheKeptPathUntilTouchdown) {
  mpc::FlightSwing f;
  f.valid = true;
  f.t_lift = 1.0;
  f.t_touch = 1.4;
  f.p_lift = Vec3(0.0, 0.1, 0.03);
  f.p_apex = Vec3(0.15, 0.1, 0.33);
  f.v_apex = Vec3(1.0, 0.0, 0.0);
  f.p_touch = Vec3(0.3, 0.1, 0.23);
  f.v_touch = Vec3(0.0, 0.0, -0.2);
  Vec3 p, v, a;
  f.sample(1.0, &p, &v, &a);
  EXPECT_LT((p - f.p_lift).norm(), 1e-12);
  EXPECT_LT(v.norm(), 1e-12);
  f.sample(1.2, &p, &v, &a);
  EXPECT_LT((p - f.p_apex).norm(), 1e-12);
  EXPECT_LT((v - f.v_apex).norm(), 1e-12);
  f.sample(1.4 - 1e-12, &p, &v, &a);
  EXPECT_LT((p - f.p_touch).norm(), 1e-9);
  EXPECT_LT((v - f.v_touch).norm(), 1e-9);
  for (double t : {1.03, 1.17, 1.25, 1.36}) {
    Vec3 pp, vp, ap, pm, vm, am;
    const double h = 1e-6;
    f.sample(t, &p, &v, &a);
    f.sample(t + h, &pp, &vp, &ap);
    f.sample(t - h, &pm, &vm, &am);
    EXPECT_LT((v - (pp - pm) / (2 * h)).norm(), 1e-6) << t << ": " << v.transpose() << " fd " << ((pp - pm) / (2 * h)).transpose();
    EXPECT_LT((a - (vp - vm) / (2 * h)).norm(), 1e-4) << t << ": " << a.transpose() << " fd " << ((vp - vm) / (2 * h)).transpose();
  }
  EXPECT_TRUE(f.covers(1.39));
  EXPECT_FALSE(f.covers(1.4));
  EXPECT_FALSE(f.covers(0.99));
}

// The hind-landing guess near a 0.20 m step at x = 1 (BoxTerrain, edges smoothed over 2 cm):
// flat ground keeps the nominal; 6 cm before the riser it moves back to >= 12 cm before it
// (nearer than >= 6 cm past the edge); 3 cm past the edge it moves on to >= 6 cm past it; a
// step down 4 cm ahead sends it back from the edge.
TEST(RecedingHorizon, StepClearFootholdMovesLandingsOffRisersAndEdges) {
  terrain::Box box;
  box.center = Vec3(2.0, 0.0, 0.1);
  box.size = Vec3(2.0, 4.0, 0.2);
  const terrain::BoxTerrain step(0.0, {box});
  const terrain::FlatTerrain flat(0.0);
  const planner::Vec2 fwd(1.0, 0.0);
  const mpc::StepClearance c;

  const planner::Vec2 on_flat = mpc::stepClearFoothold(flat, planner::Vec2(0.94, 0.1), fwd, c);
  EXPECT_DOUBLE_EQ(on_flat.x(), 0.94);
  EXPECT_DOUBLE_EQ(on_flat.y(), 0.1);
  const planner::Vec2 far = mpc::stepClearFoothold(step, planner::Vec2(0.40, 0.1), fwd, c);
  EXPECT_DOUBLE_EQ(far.x(), 0.40);

  const planner::Vec2 before = mpc::stepClearFoothold(step, planner::Vec2(0.94, 0.1), fwd, c);
  EXPECT_LE(before.x(), 1.0 - c.riser_margin + 1e-9);
  EXPECT_GE(before.x(), 1.0 - c.riser_margin - 0.03);
  EXPECT_DOUBLE_EQ(before.y(), 0.1);

  const planner::Vec2 on_edge = mpc::stepClearFoothold(step, planner::Vec2(1.03, 0.1), fwd, c);
  EXPECT_GE(on_edge.x(), 1.0 + c.edge_margin - 1e-9);
  EXPECT_LE(on_edge.x(), 1.0 + c.edge_margin + 0.04);

  // Walking the other way (heading -x) off the top: 4 cm before the drop, it moves back.
  const planner::Vec2 back(-1.0, 0.0);
  const planner::Vec2 drop = mpc::stepClearFoothold(step, planner::Vec2(1.04, 0.1), back, c);
  EXPECT_GE(drop.x(), 1.0 + c.edge_margin - 1e-9);

  // Heading along the edge: the probe line never crosses it, nothing changes.
  const planner::Vec2 along = mpc::stepClearFoothold(step, planner::Vec2(0.5, 0.1), planner::Vec2(0.0, 1.0), c);
  EXPECT_DOUBLE_EQ(along.x(), 0.5);
  // A zero heading is no direction: unchanged.
  const planner::Vec2 none = mpc::stepClearFoothold(step, planner::Vec2(0.94, 0.1), planner::Vec2(0.0, 0.0), c);
  EXPECT_DOUBLE_EQ(none.x(), 0.94);
}

// The previous plan's swing sample lies below this cycle's terrain (a newer map put a box where
// the swing is): the task lifts the foot onto the surface instead of being rejected.
TEST(RecedingHorizon, ASwingBelowTheNewTerrainIsLiftedOntoItsSurface) {
  Fixture fx;
  mpc::MpcPlan plan;
  int foot = 0;
  std::string why;
  ASSERT_TRUE(firstPlanFromStanding(fx, &plan, &foot, &why)) << why;
  const planner::FootSchedule s = plan.solution.schedule(foot);
  const double t_next = 0.5 * (s.lift_off + s.touchdown);
  const Vec3 swing = plan.sample(t_next).foot_position[static_cast<size_t>(foot)];
  // A box 0.25 m high under the swinging foot only (the others stand on the ground).
  const double top = 0.25;
  ASSERT_LT(swing.z(), top + fx.model.foot_radius) << "the box must reach above the planned swing";
  terrain::Box box;
  box.center = Eigen::Vector3d(swing.x(), swing.y(), 0.5 * top);
  box.size = Eigen::Vector3d(0.08, 0.08, top);
  const auto boxed = std::make_shared<terrain::BoxTerrain>(0.0, std::vector<terrain::Box>{box});
  const mpc::Measurement now = mpc::measurementOnPlan(plan, t_next - 0.05);
  const planner::BaseState predicted = mpc::predictBase(plan, t_next, now, mpc::PredictionGains{});
  bool clamped = false;
  const planner::Goal goal = mpc::segmentGoal(predicted, mpc::UserGoal{kGoalAheadM, 0.0, 0.0}, mpc::SegmentLimits{}, &clamped);
  const planner::Task next = mpc::nextTask(&plan, t_next, now, predicted, goal, boxed, fx.gait, fx.model, fx.params);
  const planner::FootState& f = next.feet[static_cast<size_t>(foot)];
  ASSERT_EQ(f.phase, planner::FootPhase::kSwing);
  EXPECT_NEAR(f.position.z(), boxed->height(swing.x(), swing.y()) + fx.model.foot_radius, 1e-9)
      << "planned swing at z " << swing.z();
  EXPECT_DOUBLE_EQ(f.position.x(), swing.x());
  EXPECT_NO_THROW(next.validate(fx.model, fx.params));
  // Feet above the new terrain keep the plan's sample.
  const planner::Task same = mpc::nextTask(&plan, t_next, now, predicted, goal, fx.flat, fx.gait, fx.model, fx.params);
  EXPECT_DOUBLE_EQ(same.feet[static_cast<size_t>(foot)].position.z(), swing.z());
}
