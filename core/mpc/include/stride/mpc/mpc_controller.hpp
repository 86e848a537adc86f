#pragma once
// One MPC cycle (paper Fig. 2, Sec. III-B/D), without threads or clocks: predict the state at the
// next plan's start, build the constant-size task, initialize, run at most N Ipopt iterations
// while refreshing the initial-state constraint from newer measurements at every iteration, and
// decide whether the plan is good enough to hand over (else: the paper's fallback, keep the
// previous plan another cycle). The runtime's MPC thread calls cycle(); in lockstep its
// MeasurementSource blocks until the sim time of each iteration has come, so the result depends
// on sim time alone.

#include <stride/mpc/receding_horizon.hpp>

#include <memory>
#include <string>
#include <vector>

namespace stride::mpc {

// Newer measurements during a solve: iteration i (0-based) asks once; return false to keep the
// current target (e.g. shutting down).
class MeasurementSource {
 public:
  virtual ~MeasurementSource() = default;
  virtual bool measurementForIteration(int iteration, Measurement* m) = 0;
};

// Chooses the task's timing/goal and the initial guess of each cycle.
class CycleInitializer {
 public:
  virtual ~CycleInitializer() = default;
  virtual const char* name() const = 0;
  // May change the task's goal or gait (LMTR proposes its own); the default keeps it.
  virtual planner::Task prepare(const planner::Task& task, const UserGoal& /*goal*/) { return task; }
  virtual std::vector<double> guess(const planner::TrajectoryProblem& problem, const MpcPlan* previous, double t_next) = 0;
};

// Sec. III-B: the previous solution's overlap reused, the rest interpolated to the goal.
class RecedingHeuristic final : public CycleInitializer {
 public:
  RecedingHeuristic() = default;
  explicit RecedingHeuristic(const HeuristicGuessOptions& options) : options_(options) {}
  const char* name() const override { return "heuristic"; }
  std::vector<double> guess(const planner::TrajectoryProblem& problem, const MpcPlan* previous, double t_next) override {
    return heuristicGuess(problem, previous, t_next, options_);
  }

 private:
  HeuristicGuessOptions options_;
};

// The refinement's Ipopt settings: Ipopt's own start (bound push, adaptive barrier) from the
// initializer's guess, with the planner's best-iterate return scored like acceptance. A warm start
// (barrier 1e-4, monotone) did better on perfect-tracking chains (stride_mpc_chain: 20 of 20
// against 16 of 20) but worse in closed loop: the SIL trot at 50 iterations fell with it and
// reached the goal without a fallback cycle without it.
planner::SolverOptions refinementSolverOptions();

struct MpcConfig {
  GaitConfig gait;
  PredictionGains alpha;
  SegmentLimits limits;
  planner::SolverOptions solver = refinementSolverOptions();  // max_iterations = N
  // A refined plan is used when each constraint group's worst violation is within its limit (rows
  // are SI: m, rad, m/s; m/s^2 for the 1/m-scaled dynamics; the superquadric's value; forces in
  // units of m g). The dynamics and acceleration-continuity limits (0.5 m/s^2: 26 N on 52 kg)
  // sit below what converged plans show between their 0.1 s collocation points (~60 N), and the
  // WBC's feedback absorbs them; the initial state must hold to 2 cm (rad, m/s).
  double accept_max_violation = 5e-2;  // groups without a limit of their own
  std::vector<std::pair<std::string, double>> accept_group_limits = {
      {"dynamics", 0.5}, {"base_acceleration_continuity", 0.5}, {"range_of_motion", 0.15},
      {"goal", 0.1},     {"initial_base", 0.02},                {"initial_feet", 0.02}};

  int first_cycle_max_iterations = 200;  // without a previous plan (start, or after it ran out): the
                                         // robot stands meanwhile, so the first plan may take longer
  // A robot that is down is not planned for (the cold solve from such a state can run for
  // minutes and no plan would help): roll or pitch beyond this, or the CoM this close above the
  // mean foot height, fails the cycle at once ("robot down"), and the runtime stands / damps.
  double max_plannable_tilt_rad = 0.8;
  double min_plannable_com_height_m = 0.25;
  double measurement_slack_s = 0.02;   // a measurement this much older than the plan in force still builds on it
  bool in_solver_updates = true;       // refresh the initial-state target at every iteration
  bool reuse_duals = false;            // start Ipopt from the previous accepted solve's multipliers
};

struct CycleReport {
  int64_t cycle = 0;
  double t_next = 0.0;
  bool accepted = false;
  std::string reason;  // why not accepted: "solver: ...", "violation ...", "task: ..."
  bool goal_clamped = false;
  planner::SolverStats stats;
  double init_ms = 0.0;
  double guess_inf_pr = 0.0;      // the initial guess's worst violation, and where
  std::string guess_worst_group;
  std::string guess_worst_detail;    // describeWorstViolation of the guess
  bool guess_from_rejected = false;  // the guess continued the last rejected cycle's best iterate
  int foothold_keep_outs = 0;        // keep-out rows placed (PlannerParams::foothold_keep_out)
  int footholds_crossed = 0;         // steps in place moved past an edge (PlannerParams::foothold_keep_out_cross)
  int target_updates = 0;
  planner::BaseState first_target, last_target;
  int variables = 0, constraints = 0;
};

class MpcController {
 public:
  MpcController(const robot::RobotDescription& robot, const planner::PlannerModel& model,
                const planner::PlannerParams& params, const MpcConfig& config, std::unique_ptr<CycleInitializer> initializer);

  // Plans the segment starting at t_next from the measurement `now` (taken at now.t < t_next)
  // and the plan in force. Returns the new plan, or nullptr when the cycle failed (report says why).
  std::shared_ptr<const MpcPlan> cycle(int64_t k, double t_next, const Measurement& now, MeasurementSource* updates,
                                       const UserGoal& goal, terrain::TerrainPtr terrain, const MpcPlan* previous,
                                       CycleReport* report);

  // > 0: the next cycles' solves stop after this much wall time and return their best iterate
  // (real time); 0: iteration caps only (lockstep, deterministic).
  void setWallTimeLimit(double seconds) { wall_limit_s_ = seconds; }

  const MpcConfig& config() const { return config_; }
  const planner::PlannerModel& model() const { return model_; }
  const CycleInitializer& initializer() const { return *initializer_; }

 private:
  const robot::RobotDescription& robot_;
  planner::PlannerModel model_;
  planner::PlannerParams params_;
  MpcConfig config_;
  std::unique_ptr<CycleInitializer> initializer_;
  double wall_limit_s_ = 0.0;
  planner::PrimalDual last_point_;  // of the last accepted plan (constant-size problem: same dimensions)
  // The best iterate of the last cycle when it was rejected: the plan in force stays the older
  // one, but this started from a newer state, so the next guess may build on it instead.
  std::shared_ptr<const MpcPlan> last_rejected_;
  double clock_origin_ = 0.0;  // s: t_next of the last plan from scratch (GaitConfig::clock_origin)
};

}  // namespace stride::mpc
