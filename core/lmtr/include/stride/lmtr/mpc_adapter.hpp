#pragma once
// LMTR as the MPC's CycleInitializer (core/mpc): header-only, so stride_lmtr does not depend on
// stride_mpc; a target that includes this links both. gamma (x's goal beyond the horizon) is the
// user's goal, brought within gamma_max_distance of the start along the line to it (the expert
// data's gamma is the intended pose 1.6 s ahead: speed x 1.2..1.6 s, so the distance asks for a
// speed). Terrain features come from a caller-supplied function (perception's edges; none on flat
// ground).
//
// In the receding horizon at a few Hz most of the new horizon was planned (and refined to
// feasibility) by the previous cycle; a decoded segment has small independent errors everywhere
// (millimetres in base positions are m/s^2 in the acceleration-continuity and dynamics rows), so
// a raw decoded guess starts far from feasible and 10 iterations do not repair it (measured with
// stride_lmtr_replay: violations 4-17 before, 0.3-3500 after). The options below keep what is
// already known and use the decoder for what is new:
//  - keep_stance_lift_offs: mid-gait, feet in stance keep the lift-off the task was given (the
//    previous plan's, continued by mpc::nextTask) instead of the decoded one, so the problem's
//    contact timing agrees with the plan the robot is executing;
//  - reuse_previous: the previous plan's base, next swings and forces where it covers the new
//    horizon (reusePreviousPlan), the decoded segment for the rest, joined smoothly;
//  - make_base_c2 / fit_forces: LmtrGuessOptions of the decoded part (see initializer.hpp).

#include <stride/lmtr/initializer.hpp>
#include <stride/mpc/mpc_controller.hpp>

#include <array>
#include <cmath>
#include <functional>
#include <memory>

namespace stride::lmtr {

struct LmtrCycleOptions {
  bool keep_task_lift_offs = true;
  bool keep_swing_feet_lift_offs = true;
  bool repair_overlaps = true;  // repairGaitOverlaps on the prepared timing
  bool reuse_previous = true;
  bool make_base_c2 = false;
  bool fit_forces = true;
  double force_ridge = 1e-3;
  double speed_step = 0.1;   // m/s: gamma asks for at most this much more speed than the start's (0: off)
  double gamma_lead = 1.6;   // s: the expert data's gamma lead (stride_lmtr_gen --gamma-lead)
};

class LmtrCycleInitializer final : public mpc::CycleInitializer {
 public:
  using FeatureSource = std::function<std::vector<TerrainFeature>(const planner::Task&)>;
  LmtrCycleInitializer(std::unique_ptr<LmtrInitializer> lmtr, double gamma_max_distance = 1.1,
                       FeatureSource features = nullptr)
      : lmtr_(std::move(lmtr)), gamma_max_distance_(gamma_max_distance), features_(std::move(features)) {}

  const char* name() const override { return "lmtr"; }

  planner::Task prepare(const planner::Task& task, const mpc::UserGoal& goal) override {
    InitializerInput in;
    in.task = task;
    const double dx = goal.x - task.start.position.x(), dy = goal.y - task.start.position.y();
    // The expert's gamma is its intended pose gamma_lead s ahead, so its distance asks for a
    // speed: ask for at most speed_step more than the robot has now (a standing robot is not asked
    // to reach full speed within one segment), within gamma_max_distance.
    double reach = gamma_max_distance_;
    if (options_.speed_step > 0.0) {
      const double v = std::hypot(task.start.linear_velocity.x(), task.start.linear_velocity.y());
      reach = std::min(reach, options_.gamma_lead * (v + options_.speed_step));
    }
    const double d = std::hypot(dx, dy), s = d > reach ? reach / d : 1.0;
    in.gamma = Pose2{task.start.position.x() + s * dx, task.start.position.y() + s * dy, goal.yaw};
    if (features_) in.features = features_(task);
    last_gamma_ = in.gamma;
    planner::Task prepared = lmtr_->prepare(in);
    kept_timing_.fill(false);
    if (options_.keep_task_lift_offs && midGait(task))
      for (std::size_t i = 0; i < task.feet.size(); ++i)
        if (options_.keep_swing_feet_lift_offs || task.feet[i].phase == planner::FootPhase::kStance) {
          prepared.gait.offsets[i] = task.gait.offsets[i];
          kept_timing_[i] = true;
        }
    if (options_.repair_overlaps && repairGaitOverlaps(&prepared) > 0) kept_timing_.fill(true);
    return prepared;
  }

  std::vector<double> guess(const planner::TrajectoryProblem& problem, const mpc::MpcPlan* previous,
                            double t_next) override {
    LmtrGuessOptions& g = lmtr_->guessOptions();
    g.make_base_c2 = options_.make_base_c2;
    g.fit_forces = options_.fit_forces && !(options_.reuse_previous && previous);
    g.force_ridge = options_.force_ridge;
    std::vector<double> v = lmtr_->guess(problem);
    // Feet whose timing is the task's: their durations are the problem's nominal ones (the decoded
    // ones belong to another schedule and would be clipped into the duration window).
    const planner::ProblemLayout& L = *problem.layout();
    for (std::size_t i = 0; i < kept_timing_.size(); ++i) {
      if (!kept_timing_[i]) continue;
      const planner::FootLayout& f = L.feet[i];
      v[static_cast<std::size_t>(f.offset + planner::foot_var::kStance1Duration)] = f.nominal_stance1;
      v[static_cast<std::size_t>(f.offset + planner::foot_var::kSwingDuration)] = f.nominal_swing;
    }
    projectOntoInitialState(problem, &v);
    if (options_.reuse_previous && previous && previous->solution.valid()) {
      reusePreviousPlan(problem, previous->solution, t_next - previous->t0, &v);
      projectOntoInitialState(problem, &v);
      if (options_.fit_forces) {
        fitForcesToDynamics(problem, &v, options_.force_ridge);
        projectOntoInitialState(problem, &v);
      }
    }
    return v;
  }

  const LmtrInitializer& lmtr() const { return *lmtr_; }
  LmtrCycleOptions& options() { return options_; }
  const Pose2& lastGamma() const { return last_gamma_; }  // gamma of the last prepare()

 private:
  // A task of a robot already walking (not the standing start, whose timing LMTR chooses).
  static bool midGait(const planner::Task& task) {
    for (const planner::FootState& f : task.feet)
      if (f.phase == planner::FootPhase::kSwing || f.time_in_phase > 0.0) return true;
    return false;
  }

  std::unique_ptr<LmtrInitializer> lmtr_;
  double gamma_max_distance_;
  FeatureSource features_;
  LmtrCycleOptions options_;
  std::array<bool, planner::kNumFeet> kept_timing_{};
  Pose2 last_gamma_;
};

}  // namespace stride::lmtr
