#pragma once
// Everything the onboard runtime adds for locomotion (walk, trot): the MPC controller and its
// thread, the plan hand-over, the WBC's plan reference, goal input (scenario goals, overridden by
// goal_t on STRIDE_GOAL), terrain for the planner, and telemetry (plan_t, solver_stats_t).
// The onboard assembles a WalkingStack when the gait is not `stand`.

#include <stride/runtime/mpc_runtime.hpp>
#include <stride/runtime/mpc_telemetry.hpp>
#include <stride/runtime/onboard.hpp>
#include <stride/runtime/periodic_task.hpp>
#include <stride/runtime/telemetry.hpp>
#include <stride/scenario/scenario.hpp>
#ifdef STRIDE_HAVE_PERCEPTION
#include <stride/runtime/perception_runtime.hpp>
#endif

#include <nlohmann/json.hpp>

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace lcm {
class LCM;
}

namespace stride::runtime {

struct GaitPreset {
  double rate_hz = 10.0;
  mpc::GaitConfig gait;
  double max_speed_mps = 0.5;  // segment goals: max_distance = speed * horizon
  int max_iterations = 10;
  double refresh_budget_fraction = 0.7;  // MpcRuntimeConfig's: share of a solve with in-solver refreshes
  double swing_max_vertical_acceleration = planner::PlannerParams{}.swing_path_max_vertical_acceleration;  // m/s^2
  double w_base_height = 10.0;  // planner weight of the base height over the terrain (start to goal)
  // At this many iterations per cycle or fewer the phase durations stay within
  // few_iterations_duration_window of the gait timing (PlannerParams::duration_window; a
  // --planner-param of that name still wins). 0: never.
  int few_iterations = 0;
  double few_iterations_duration_window = 0.08;
  // Added to the planner model's nominal CoM height: the base height the plans are pulled to
  // (w_base_height) and the naive guess's. 0: the robot's nominal standing height.
  double base_height_offset_m = 0.0;
  // The perception's step handling (elevation::ProcessParams of the same names; defaults: off,
  // the slope cost |grad| at 0.04 m).
  double map_shadow_fill_radius_m = 0.0;
  double foothold_slope_sigma_m = 0.04;
  double foothold_slope_power = 1.0;
  double foothold_slope_weight = 1.0;
  double foothold_riser_cost_weight = 0.0;
  double foothold_riser_cost_falloff = 1.25;  // ProcessParams::riser_cost_falloff's default
  // mpc::HeuristicGuessOptions::hind_step_clearance (the heuristic initializer's hind landings).
  bool hind_step_clearance = false;
  double hind_riser_margin_m = mpc::StepClearance{}.riser_margin;  // its riser and edge margins
  double hind_edge_margin_m = mpc::StepClearance{}.edge_margin;
  // The planner's range-of-motion box raised by this much (its centre, the nominal foot, higher
  // in the base frame): it reaches less far down, where the box let a front foot plan 0.73 m
  // below its hip (the leg reaches 0.63 m) and land in the air on a step down.
  double range_of_motion_raise_m = 0.0;
  // The gait's planner settings (planner::setParam names), applied after the stack's own and
  // before --planner-param (which still wins).
  std::vector<std::pair<std::string, double>> planner_params;
};
// Sets one of the preset's map and foothold fields by its name without the prefix
// (shadow_fill_radius_m, slope_sigma_m, slope_power, slope_weight, riser_cost_weight, riser_cost_falloff,
// hind_riser_margin_m, hind_edge_margin_m, range_of_motion_raise_m, clock_lift_offs 0|1: the
// gait's mpc::GaitConfig::clock_lift_offs, hind_step_clearance 0|1); unknown names and values out
// of range throw
// std::invalid_argument.
void setMapParam(GaitPreset& preset, const std::string& name, double value);
// "walk": the paper's 1 Hz, 3 s horizon; "trot": 1.2 s horizon (paper: 2 Hz over 1 s; the
// target here 10 Hz). The rate passed overrides the preset's (<= 0 keeps it).
GaitPreset gaitPreset(scenario::Gait gait, double rate_hz);

// The shipped LMTR models (models/*.lmtr); $STRIDE_LMTR_MODEL / $STRIDE_LMTR_TERRAIN_MODEL override.
std::string defaultLmtrModelPath(bool terrain);

struct WalkingOptions {
  scenario::Scenario scenario;
  bool lockstep = true;
  std::string lcm_url;
  double start_s = 1.5;          // first MPC release (after the stand-up)
  double rate_hz = 0.0;          // <= 0: the gait preset's
  int max_iterations = 0;        // <= 0: the preset's
  double max_speed_mps = 0.0;    // <= 0: the preset's (walk 0.1, trot 0.35, lmtr 0.7); segment goals at most this far per second
  std::vector<std::pair<std::string, double>> planner_params;  // planner::setParam after the stack's own
  std::vector<std::pair<std::string, double>> map_params;      // setMapParam after the gait preset's
  double cold_start_lead_s = 1.2;  // real time: a plan from rest starts this long after its release
  bool stop_at_goal = true;        // false: keep trotting in place at the goal (MpcRuntimeConfig)
  std::string tracking_csv;      // planned vs executed log, written at stop() when set
  std::string solver_csv;        // cost and inf_pr per iteration per cycle, written at stop() when set
  std::string cycle_csv;         // one row per MPC cycle (guess, targets, outcome), written at stop() when set
  std::string lmtr_model;        // gait lmtr: model file; empty: defaultLmtrModelPath()
  int mpc_rt_priority = 60;
  int mpc_cpu = -1;
  int perception_cpu = -1;       // < 0: not pinned
  // Perception (Sec. III-E, runtime/perception): the planner's terrain is the newest 6 Hz map.
  // Auto: on when depth frames have arrived by the first MPC cycle, else the scenario's true
  // terrain (flat runs without depth). Off: the scenario's true terrain.
  enum class Perception { Auto, On, Off };
  Perception perception = Perception::Auto;
  int perception_rt_priority = 40;  // below the MPC
  double depth_ignore_from_s = -1.0, depth_ignore_for_s = 0.0;  // fault: discard depth in this window
};

class WalkingStack final : public OnboardExtension {
 public:
  WalkingStack(const WalkingOptions& options, const robot::RobotDescription& robot, RuntimeClock* clock);
  ~WalkingStack() override;
  ReferenceSource* reference() override { return reference_.get(); }
  void addTiming(TimingPublisher* publisher) override;
  void start() override;
  void stop() override;  // stops the tasks and joins; idempotent
  std::string summaryJson() const override { return summary().dump(); }
  nlohmann::json summary() const;

 private:
  std::unique_ptr<mpc::CycleInitializer> makeInitializer() const;
  std::string lmtrModelPath() const;  // the LMTR model file this stack loads (gait lmtr)
  void onCycle(const mpc::CycleReport& report, const mpc::MpcPlan* plan);
  mpc::UserGoal goalAt(double t);
  void lcmLoop();
  terrain::TerrainPtr terrainFor(double t);  // MPC thread: the perceived map, or the true terrain

  WalkingOptions options_;
  const robot::RobotDescription& robot_;
  RuntimeClock* clock_;
  GaitPreset preset_;
  planner::PlannerModel model_;
  planner::PlannerParams params_;
  terrain::TerrainPtr terrain_;
  std::unique_ptr<mpc::MpcController> controller_;
  StateHistory history_;
  PlanBuffer<mpc::MpcPlan> plans_;
  std::unique_ptr<MpcRuntime> runtime_;
  std::unique_ptr<PlanReferenceSource> reference_;
  std::unique_ptr<PeriodicTask> task_;
  std::unique_ptr<lcm::LCM> lcm_;
  std::thread lcm_thread_;
  std::atomic<bool> lcm_stop_{false};
  std::mutex goal_mutex_;
  bool have_lcm_goal_ = false;
  mpc::UserGoal lcm_goal_;
  int64_t goals_received_ = 0, goals_rejected_ = 0;
  int64_t telemetry_seq_ = 0;
  int reasons_printed_ = 0;
  std::vector<std::array<double, 4>> solver_rows_;  // cycle, iteration, cost, inf_pr
  std::vector<std::string> cycle_rows_;
  std::unique_ptr<TrackingLog> tracking_;
  bool stopped_ = false;
#ifdef STRIDE_HAVE_PERCEPTION
  std::unique_ptr<PerceptionRuntime> perception_;
  std::unique_ptr<PeriodicTask> perception_task_;
  int perception_decided_ = 0;  // MPC thread: 0 not yet, 1 planning on the map, -1 on the true terrain
  std::vector<std::array<double, 2>> planned_footholds_;  // touchdowns within a plan's first period
#endif
};

}  // namespace stride::runtime
