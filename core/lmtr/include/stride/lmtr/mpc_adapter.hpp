#pragma once
// LMTR as the MPC's CycleInitializer (core/mpc): header-only, so stride_lmtr does not depend on
// stride_mpc; a target that includes this links both. gamma (x's goal beyond the horizon) is the
// user's goal, brought within gamma_max_distance of the start along the line to it (the expert
// data's gamma lies 1.6 s ahead on the intended path: about 0.3-0.8 m). Terrain features come
// from a caller-supplied function (perception's edges; none on flat ground).

#include <stride/lmtr/initializer.hpp>
#include <stride/mpc/mpc_controller.hpp>

#include <cmath>
#include <functional>
#include <memory>

namespace stride::lmtr {

class LmtrCycleInitializer final : public mpc::CycleInitializer {
 public:
  using FeatureSource = std::function<std::vector<TerrainFeature>(const planner::Task&)>;
  LmtrCycleInitializer(std::unique_ptr<LmtrInitializer> lmtr, double gamma_max_distance = 0.8,
                       FeatureSource features = nullptr)
      : lmtr_(std::move(lmtr)), gamma_max_distance_(gamma_max_distance), features_(std::move(features)) {}

  const char* name() const override { return "lmtr"; }

  planner::Task prepare(const planner::Task& task, const mpc::UserGoal& goal) override {
    InitializerInput in;
    in.task = task;
    const double dx = goal.x - task.start.position.x(), dy = goal.y - task.start.position.y();
    const double d = std::hypot(dx, dy), s = d > gamma_max_distance_ ? gamma_max_distance_ / d : 1.0;
    in.gamma = Pose2{task.start.position.x() + s * dx, task.start.position.y() + s * dy, goal.yaw};
    if (features_) in.features = features_(task);
    return lmtr_->prepare(in);
  }

  std::vector<double> guess(const planner::TrajectoryProblem& problem, const mpc::MpcPlan* /*previous*/,
                            double /*t_next*/) override {
    return lmtr_->guess(problem);
  }

  const LmtrInitializer& lmtr() const { return *lmtr_; }

 private:
  std::unique_ptr<LmtrInitializer> lmtr_;
  double gamma_max_distance_;
  FeatureSource features_;
};

}  // namespace stride::lmtr
