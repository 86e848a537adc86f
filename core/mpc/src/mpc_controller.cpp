#include "stride/mpc/mpc_controller.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace stride::mpc {

namespace {

// Refreshes the initial-state target from the newest measurement at every Ipopt iteration:
// eq. (3)-(4) again with the newer tracking error. Footholds of stance feet stay those of the task.
class RefreshingProvider final : public planner::InitialStateProvider {
 public:
  RefreshingProvider(MeasurementSource* source, const MpcPlan* previous, double t_next, const PredictionGains& alpha,
                     planner::InitialStateTarget target, CycleReport* report)
      : source_(source), previous_(previous), t_next_(t_next), alpha_(alpha), target_(std::move(target)), report_(report) {}

  bool update(int iteration, planner::InitialStateTarget* target) override {
    Measurement m;
    if (!source_ || !previous_ || !source_->measurementForIteration(iteration, &m)) return false;
    if (!(m.t <= t_next_)) return false;  // never predict from a measurement past the plan start
    target_.base = predictBase(*previous_, t_next_, m, alpha_);
    *target = target_;
    ++report_->target_updates;
    report_->last_target = target_.base;
    return true;
  }

 private:
  MeasurementSource* source_;
  const MpcPlan* previous_;
  double t_next_;
  PredictionGains alpha_;
  planner::InitialStateTarget target_;
  CycleReport* report_;
};

double msSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

planner::SolverOptions refinementSolverOptions() {
  planner::SolverOptions o;
  o.max_iterations = 10;
  return o;
}

MpcController::MpcController(const robot::RobotDescription& robot, const planner::PlannerModel& model,
                             const planner::PlannerParams& params, const MpcConfig& config,
                             std::unique_ptr<CycleInitializer> initializer)
    : robot_(robot), model_(model), params_(params), config_(config), initializer_(std::move(initializer)) {
  model_.validate();
  params_.validate();
  if (!initializer_) throw std::invalid_argument("MpcController: no initializer");
  if (config_.solver.max_iterations < 1) throw std::invalid_argument("MpcController: max_iterations must be >= 1");
}

std::shared_ptr<const MpcPlan> MpcController::cycle(int64_t k, double t_next, const Measurement& now,
                                                    MeasurementSource* updates, const UserGoal& goal,
                                                    terrain::TerrainPtr terrain, const MpcPlan* previous,
                                                    CycleReport* report) {
  *report = CycleReport{};
  report->cycle = k;
  report->t_next = t_next;
  // Real time: the newest state may predate the plan in force by a tick or two (the WBC thread
  // had not run yet at this release); the plan's start stands in for it then.
  const MpcPlan* prev = (previous && previous->covers(t_next) &&
                         (previous->covers(now.t) || (now.t < previous->t0 && now.t >= previous->t0 - config_.measurement_slack_s)))
                            ? previous
                            : nullptr;
  {
    double feet_z = 0.0;
    for (const Vec3& f : now.foot) feet_z += f.z() / static_cast<double>(now.foot.size());
    const double tilt = std::max(std::abs(now.com.euler.x()), std::abs(now.com.euler.y()));
    const double height = now.com.position.z() - feet_z;
    // (A non-finite measurement is not "down": the task check below names it.)
    if (tilt > config_.max_plannable_tilt_rad || height < config_.min_plannable_com_height_m) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "robot down: tilt %.2f rad, CoM %.3f m above the feet (limits %.2f rad, %.3f m)", tilt,
                    height, config_.max_plannable_tilt_rad, config_.min_plannable_com_height_m);
      report->reason = buf;
      return nullptr;
    }
  }
  const auto t_init = std::chrono::steady_clock::now();
  std::unique_ptr<planner::TrajectoryProblem> problem;
  std::vector<double> x0;
  try {
    const planner::BaseState predicted = prev ? predictBase(*prev, t_next, now, config_.alpha) : now.com;
    const planner::Goal g = segmentGoal(predicted, goal, config_.limits, &report->goal_clamped);
    if (!prev) clock_origin_ = t_next;  // a plan from scratch starts the gait clock
    GaitConfig gait = config_.gait;
    gait.clock_origin = clock_origin_;
    planner::Task task = nextTask(prev, t_next, now, predicted, g, std::move(terrain), gait, model_, params_);
    task = initializer_->prepare(task, goal);
    problem = std::make_unique<planner::TrajectoryProblem>(model_, params_, task);
    x0 = initializer_->guess(*problem, prev, t_next);
    // After a rejection the plan in force is a cycle older than the task: its overlap is shorter
    // and its prediction staler, and in real time rejections cascaded (guesses 100-1000x worse
    // each cycle until the plan ran out). The rejected best iterate started from a newer state;
    // whichever guess is closer to feasible (by the acceptance measure) is refined.
    if (prev && last_rejected_ && last_rejected_->covers(t_next) && last_rejected_->t0 > prev->t0) {
      std::vector<double> x1 = initializer_->guess(*problem, last_rejected_.get(), t_next);
      const double v0 = problem->relativeViolation(x0.data(), config_.accept_group_limits, config_.accept_max_violation);
      const double v1 = problem->relativeViolation(x1.data(), config_.accept_group_limits, config_.accept_max_violation);
      if (v1 < v0) {
        x0 = std::move(x1);
        report->guess_from_rejected = true;
      }
    }
    report->footholds_crossed = problem->crossPinnedFootholds(x0.data());
    report->foothold_keep_outs = static_cast<int>(problem->placeFootholdKeepOuts(x0.data()).size());
    report->first_target = predicted;
    report->last_target = predicted;
  } catch (const std::exception& e) {
    report->reason = std::string("task: ") + e.what();
    report->init_ms = msSince(t_init);
    return nullptr;
  }
  report->init_ms = msSince(t_init);
  report->guess_worst_detail = problem->describeWorstViolation(x0.data(), &report->guess_inf_pr, &report->guess_worst_group);
  report->variables = problem->numVariables();
  report->constraints = problem->numConstraints();

  RefreshingProvider provider(updates, prev, t_next, config_.alpha, problem->initialStateTarget(), report);
  planner::SolverOptions options = config_.solver;
  // A capped refinement returns its best iterate by the measure plans are accepted by.
  options.best_iterate_group_limits = config_.accept_group_limits;
  options.best_iterate_default_limit = config_.accept_max_violation;
  if (!prev) options.max_iterations = std::max(options.max_iterations, config_.first_cycle_max_iterations);
  if (wall_limit_s_ > 0.0) options.max_wall_time_s = std::max(1e-3, wall_limit_s_ - 1e-3 * report->init_ms);
  const bool duals = config_.reuse_duals && prev && last_point_.lambda.size() == static_cast<size_t>(problem->numConstraints()) &&
                     last_point_.z_lower.size() == x0.size();
  const planner::SolveResult r = planner::solve(*problem, x0, options, config_.in_solver_updates ? &provider : nullptr,
                                                duals ? &last_point_ : nullptr);
  report->stats = r.stats;
  const bool finite = std::isfinite(r.stats.final_inf_pr) && std::isfinite(r.stats.final_cost);
  if (!finite) {
    report->reason = "non-finite result (" + r.stats.status + ")";
    return nullptr;
  }
  std::string group;
  double violation = 0.0;
  const double relative = problem->relativeViolation(r.point.x.data(), config_.accept_group_limits,
                                                     config_.accept_max_violation, &group, &violation);
  auto plan = std::make_shared<MpcPlan>();
  plan->t0 = t_next;
  plan->cycle = k;
  plan->solution = r.solution;
  plan->touchdown_speed = touchdownSpeeds(r.solution);
  plan->start_feet = problem->task().feet;
  // Feet in flight at t_next keep the path their swing was planned with, landing where and when
  // this plan's fixed swing lands (nextTask took both from it).
  if (prev)
    for (int i = 0; i < kNumFeet; ++i) {
      const size_t f = static_cast<size_t>(i);
      if (plan->start_feet[f].phase != planner::FootPhase::kSwing) continue;
      const FlightSwing fs = swingInFlight(*prev, i, t_next);
      const planner::FootSchedule sch = r.solution.schedule(i);
      // Same landing (time within a tick, place within 1 cm), else the planner's own cubic.
      // Over flat ground the cubic is harmless and the closed loop was tuned with it: kept there.
      if (fs.valid && std::abs(fs.t_touch - (t_next + sch.window_start)) < 1e-3 &&
          (fs.p_touch - sch.stance1).norm() < 0.01 && unevenUnder(fs, *problem->task().terrain, model_.foot_radius)) {
        plan->flight_swing[f] = fs;
        plan->flight_swing[f].p_touch = sch.stance1;
      }
    }
  if (!(relative <= 1.0)) {
    report->reason = "violation " + std::to_string(violation) + " in " + group + " (" +
                     std::to_string(relative) + " x its limit, " + r.stats.status + ")";
    last_rejected_ = std::move(plan);
    return nullptr;
  }
  report->accepted = true;
  last_point_ = r.point;
  last_rejected_.reset();
  return plan;
}

}  // namespace stride::mpc
