#pragma once
// Initializers of the planner's NLP, chosen by configuration: the heuristic (core/init's naive
// guess, Sec. III-B) or LMTR (Sec. III-C): x from the task -> z by nearest-neighbour look-up ->
// tau = decoder(z, x) -> the final base pose becomes the problem's goal (the "mid-motion final
// state chi_f" of Fig. 7), the contact timing becomes the task's gait, and tau the initial guess.
//
// Use per planning cycle:   planner::Task t = init.prepare(input);
//                           planner::TrajectoryProblem problem(model, params, t);
//                           std::vector<double> x0 = init.guess(problem);

#include <stride/lmtr/decoder.hpp>
#include <stride/lmtr/segment.hpp>
#include <stride/planner/problem.hpp>

#include <memory>
#include <string>
#include <vector>

namespace stride::lmtr {

struct InitializerInput {
  planner::Task task;                     // state, terrain, horizon, gait (and the caller's goal)
  Pose2 gamma;                            // the SE(2) goal further ahead than the horizon (LMTR's x)
  std::vector<TerrainFeature> features;   // nearest edges ahead, nearest first (terrain models)
};

class TrajectoryInitializer {
 public:
  virtual ~TrajectoryInitializer() = default;
  virtual const char* name() const = 0;
  // The task the planner is to solve.
  virtual planner::Task prepare(const InitializerInput& input) = 0;
  // The initial guess for a problem built from the task prepare() returned.
  virtual std::vector<double> guess(const planner::TrajectoryProblem& problem) = 0;
};

// The task as given (goal and gait are the caller's), guessed by init::naiveGuess.
class HeuristicInitializer final : public TrajectoryInitializer {
 public:
  const char* name() const override { return "heuristic"; }
  planner::Task prepare(const InitializerInput& input) override { return input.task; }
  std::vector<double> guess(const planner::TrajectoryProblem& problem) override;
};

// Post-processing of a decoded guess (see guess()). Off by default (the MPC adapter does its own
// fits). Measured on held-out flat tasks (stride_lmtr_bench, exact Hessian and a warm start):
// with both on and force_ridge 1, LMTR reaches inf_pr 1e-3 in 0.54x the heuristic's iterations
// on 90 cycles, 0.595x on 360 (raw decode: 0.75x on 30 cycles; models/README.md). Under Ipopt's cold quasi-Newton settings they did
// not help (41 vs 49 iterations): there the first steps move any guess away.
struct LmtrGuessOptions {
  bool make_base_c2 = false;
  bool fit_forces = false;
  double force_ridge = 1e-3;  // relative to the largest diagonal of J J^T
  // > 0: a variable with two finite bounds decoded within this fraction of its range from one
  // of them is put on it (snapToNearbyBounds). The experts' swings sit at their 0.2 s minimum;
  // decoded at 0.20003 s, Ipopt's fraction-to-the-boundary rule cut its first step to 9 %.
  double snap_bound_fraction = 0.0;
  // prepare() gives the task the segment's whole final base state (segmentFinalState) instead of
  // its final pose (segmentGoal).
  bool pin_final_state = false;
};

// Puts every variable with two finite bounds that lies within `fraction` of its bound range of
// a bound onto that bound (the nearer one).
void snapToNearbyBounds(const planner::TrajectoryProblem& problem, double fraction, std::vector<double>* guess);

class LmtrInitializer final : public TrajectoryInitializer {
 public:
  // Throws ModelError if the model's dimensions are not those of `kind` (x) and of kTauDim.
  LmtrInitializer(std::shared_ptr<const LmtrModel> model, TaskKind kind);
  // Loads the file (ModelError naming it when missing, of another version, ...).
  static std::unique_ptr<LmtrInitializer> fromFile(const std::string& path, TaskKind kind);

  const char* name() const override { return "lmtr"; }
  // Decodes the segment for the input; the returned task has the segment's final pose as goal
  // (stop = false) and its contact timing as gait. Throws std::invalid_argument for a task the
  // segment layout cannot describe (horizon other than 1.2 s).
  planner::Task prepare(const InitializerInput& input) override;
  // The decoded tau in this problem's variables, its first base node and first footholds set to
  // the task's initial state, optionally the base made C2 (makeBaseC2) and the forces fitted to
  // the dynamics (fitForcesToDynamics), everything clipped into the bounds.
  std::vector<double> guess(const planner::TrajectoryProblem& problem) override;

  // prepare() with the given z instead of the looked-up one (diagnosis: what another latent
  // choice would give on the same task).
  planner::Task prepareWithZ(const InitializerInput& input, const Eigen::Ref<const Eigen::VectorXd>& z);
  // prepare() with the given tau in place of the decoded one (diagnosis: a perfect regressor,
  // e.g. the expert's own segment); z stays the looked-up one.
  planner::Task prepareWithTau(const InitializerInput& input, const Eigen::Ref<const Eigen::VectorXd>& tau);

  // What the last prepare() computed.
  const Eigen::VectorXd& x() const { return x_; }
  const Eigen::VectorXd& z() const { return z_; }
  const Eigen::VectorXd& tau() const { return tau_; }
  const RelativeFrame& frame() const { return frame_; }
  const LatentLookup::Result& lookupResult() const { return lookup_result_; }
  TaskKind kind() const { return kind_; }
  LmtrGuessOptions& guessOptions() { return guess_options_; }
  const LmtrModel& model() const { return *model_; }

  // The decode step alone (for timing): x given, z looked up, tau decoded. No allocation.
  void decodeX(const Eigen::Ref<const Eigen::VectorXd>& x);

 private:
  std::shared_ptr<const LmtrModel> model_;
  TaskKind kind_;
  LmtrDecoder decoder_;
  LatentLookup lookup_;
  Eigen::VectorXd x_, z_, tau_;
  RelativeFrame frame_;
  LatentLookup::Result lookup_result_;
  bool prepared_ = false;
  LmtrGuessOptions guess_options_;

  planner::Goal goalOfTau() const;  // segmentFinalState or segmentGoal, by guess_options_
};

// Fig. 7's heuristic "on the contact timing and footholds generated by the regressor": the naive
// guess of a problem whose task came from LmtrInitializer::prepare (so its nominal timing is
// LMTR's), with LMTR's second-stance footholds (and the swing apex between the footholds).
std::vector<double> heuristicGuessWithSegmentFootholds(const planner::TrajectoryProblem& problem,
                                                       const Eigen::Ref<const Eigen::VectorXd>& tau,
                                                       const RelativeFrame& frame);

// Sets base node 0 and the first footholds to the problem's initial-state target, puts the second
// footholds onto the terrain, and clips every variable into its bounds.
void projectOntoInitialState(const planner::TrajectoryProblem& problem, std::vector<double>* guess);

// Makes the base spline C2 (the problem's base acceleration continuity): keeps every node's
// position and Euler angles and the first and last nodes' rates, and solves the tridiagonal
// system v_{k-1} + 4 v_k + v_{k+1} = 3 (p_{k+1} - p_{k-1}) / dt for the interior rates. A decoded
// tau has small independent errors in positions and rates; their mismatch alone would otherwise
// show up as large acceleration jumps.
void makeBaseC2(const planner::ProblemLayout& layout, std::vector<double>* guess);

// Least-change correction of the force variables so the guess satisfies the SRBD dynamics rows
// (they are linear in the force nodes for fixed base and foot motion): one regularized step
// f += -J^T (J J^T + ridge * max diag(J J^T) I)^-1 c over the "dynamics" rows. A small ridge
// (the minimum-norm step) makes wild forces where few nodes act (friction cones are not enforced
// here); 1e-3 was measured to be a good compromise in the MPC adapter. For a whole decoded
// segment refined with the exact Hessian, ridge 1 was better (stride_lmtr_bench on held-out tasks:
// 0.40x the heuristic's iterations at 1, 0.84x at 0.03, 1.19x at 1e-3).
void fitForcesToDynamics(const planner::TrajectoryProblem& problem, std::vector<double>* guess, double ridge = 1e-3);

// Receding-horizon reuse of the previous plan inside a decoded guess (the MPC at a few Hz: most of
// the new horizon is the previous plan's, already feasible). `previous` is that plan's solution,
// `shift` the new problem's t = 0 in its time. Base nodes the previous plan covers take its values,
// later ones extrapolate its last state at constant acceleration, and a quintic over the last
// 0.6 s (C2 where it starts) brings the end to the decoded final pose and rate (the task's goal:
// LMTR's mid-motion final state). Feet whose current stance is the previous plan's stance before
// its next swing, and whose swing lands within the new horizon, keep that lift-off, swing and
// landing; force nodes whose time the previous plan covers with the foot in contact take its
// forces. Everything else stays decoded. Call projectOntoInitialState afterwards.
void reusePreviousPlan(const planner::TrajectoryProblem& problem, const planner::Solution& previous, double shift,
                       std::vector<double>* guess);

struct InitializerConfig {
  std::string type = "heuristic";  // "heuristic" | "lmtr"
  std::string lmtr_model;          // model file, for "lmtr"
  TaskKind lmtr_kind = TaskKind::kFlat;
};
// Throws std::invalid_argument for an unknown type, ModelError for a missing or bad model file.
std::unique_ptr<TrajectoryInitializer> makeInitializer(const InitializerConfig& config);

}  // namespace stride::lmtr
