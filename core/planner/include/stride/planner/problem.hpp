#pragma once
// The NLP of eq. (1): variables, bounds, constraints, costs and their analytic Jacobians, with a
// sparsity pattern fixed at construction. Independent of Ipopt (see solver.hpp).
//
// Variables (constant size for a given set of feet that start in swing):
//   base, per node k (one node every dt_base_poly over the horizon):
//     [r (3), dr/dt (3), theta (3), dtheta/dt (3)]      r = CoM, theta = (roll, pitch, yaw)
//   per foot a contiguous block (see FootVar):
//     [T_stance1, T_swing, P1 (3), apex (3), apex vxy (2), touchdown vz, P2 (3), force nodes]
//   force nodes: (f, df/dt) / (m g) for every free node of stance 1 then stance 2.
// The second stance lasts what is left of the foot's window, which ends with the base horizon.
// A foot in stance at t = 0 has its window start when that stance started (t = -time_in_phase);
// a foot in swing at t = 0 keeps that swing fixed and its window starts at touchdown.

#include <stride/planner/model.hpp>
#include <stride/planner/task.hpp>
#include <stride/spline/phase_spline.hpp>

#include <memory>
#include <string>
#include <vector>

namespace stride::planner {

namespace foot_var {
inline constexpr int kStance1Duration = 0;
inline constexpr int kSwingDuration = 1;
inline constexpr int kStance1Pos = 2;
inline constexpr int kApexPos = 5;
inline constexpr int kApexVelXY = 8;
inline constexpr int kTouchdownVz = 10;
inline constexpr int kStance2Pos = 11;
inline constexpr int kForces = 14;  // then 6 per free force node
}  // namespace foot_var

namespace base_var {
inline constexpr int kStride = 12;
inline constexpr int kPos = 0, kVel = 3, kEuler = 6, kEulerRate = 9;
}  // namespace base_var

struct FootLayout {
  int offset = 0;                // first variable of the block
  int size = 0;
  double t_start = 0.0;          // window start: -time_in_phase (stance at 0) or touchdown (swing at 0)
  bool starts_in_swing = false;
  int stance1_force_nodes = 0, stance2_force_nodes = 0;  // free force nodes
  // The task's periodic gait timing (Sec. III-B) for this foot; the optimized durations stay
  // within +-duration_window of it (and within the absolute bounds).
  double nominal_stance1 = 0.0, nominal_swing = 0.0;
  // The fixed swing in flight at t = 0 (starts_in_swing only): Hermite from (p0, v0) at t = 0 to
  // the first stance position at t_start.
  Vec3 fixed_swing_p0 = Vec3::Zero(), fixed_swing_v0 = Vec3::Zero();
  spline::PhaseSpline motion;    // over the block's local parameters
  spline::PhaseSpline force;     // in units of m g
};

// Everything that describes the variable vector and how to read it: shared by the problem and by
// the solutions made from it (immutable once built).
struct ProblemLayout {
  PlannerModel model;
  PlannerParams params;
  double horizon = 0.0;
  int num_base_nodes = 0;
  spline::NodeSpline base_linear;   // r, dr/dt
  spline::NodeSpline base_angular;  // theta, dtheta/dt
  std::array<FootLayout, kNumFeet> feet;
  int num_variables = 0;
  terrain::TerrainPtr terrain;

  int baseVar(int node, int component) const { return node * base_var::kStride + component; }
  int footVar(int foot, int local) const { return feet[static_cast<size_t>(foot)].offset + local; }
  std::string variableName(int index) const;  // for diagnostics, e.g. "base[3].r_z", "LF.T_swing"
};

// The initial-state constraint's target; it may change while the solver runs.
struct InitialStateTarget {
  BaseState base;
  std::array<Vec2, kNumFeet> foot_xy;  // stance 1 foothold (stance feet: where they stand; swing: touchdown)
};
InitialStateTarget initialStateTargetFromTask(const Task& task);

// Moves foot `foot`'s new foothold (second stance) in the variable vector x to P2 and re-centres
// its swing: the apex midway between the footholds, as high above the higher one as before, its
// velocity the straight line's (1.5 (P2 - P1) / swing duration).
void moveLanding(const ProblemLayout& layout, int foot, const Vec3& P2, double* x);

// A foothold row n . P2_xy >= offset (PlannerParams::foothold_keep_out): the foot's new foothold
// on its side of a terrain edge.
struct FootholdKeepOut {
  int foot = 0;
  Vec2 normal = Vec2::Zero();  // unit, from the edge towards the side the foothold keeps to
  double offset = 0.0;
  Vec2 edge_point = Vec2::Zero();  // where the edge was found (for diagnosis)
};

struct RowGroup {
  std::string name;
  int begin = 0, count = 0;
};

class TrajectoryProblem {
 public:
  // Validates the inputs (throws std::invalid_argument naming the problem) and builds the layout
  // and the fixed Jacobian pattern.
  TrajectoryProblem(const PlannerModel& model, const PlannerParams& params, const Task& task);
  ~TrajectoryProblem();
  TrajectoryProblem(const TrajectoryProblem&) = delete;
  TrajectoryProblem& operator=(const TrajectoryProblem&) = delete;

  int numVariables() const;
  int numConstraints() const { return num_rows_; }
  int jacobianNonZeros() const { return static_cast<int>(jac_rows_.size()); }
  const std::shared_ptr<const ProblemLayout>& layout() const { return layout_; }
  const std::vector<RowGroup>& rowGroups() const { return groups_; }
  const Task& task() const { return task_; }

  void variableBounds(double* lower, double* upper) const;
  void constraintBounds(double* lower, double* upper) const;
  double cost(const double* x) const;
  void costGradient(const double* x, double* grad) const;
  void constraints(const double* x, double* g) const;
  const std::vector<int>& jacobianRows() const { return jac_rows_; }
  const std::vector<int>& jacobianCols() const { return jac_cols_; }
  void jacobianValues(const double* x, double* values) const;

  // Hessian of the Lagrangian obj_factor * cost + sum lambda_i g_i, lower triangle, fixed pattern.
  // Exact except two documented terms that need third terrain derivatives (the foothold cost's
  // curvature comes from central differences of its analytic gradient; the friction rows' second
  // derivative of the terrain normal w.r.t. the foothold is left out): both vanish on planes.
  int hessianNonZeros() const { return static_cast<int>(hess_rows_.size()); }
  const std::vector<int>& hessianRows() const { return hess_rows_; }
  const std::vector<int>& hessianCols() const { return hess_cols_; }
  // with_constraints = false gives the cost's Hessian only (a constant, positive semi-definite
  // metric: a Gauss-Newton-like model for this mostly-feasibility problem).
  void hessianValues(const double* x, double obj_factor, const double* lambda, double* values,
                     bool with_constraints = true) const;

  // With PlannerParams::foothold_keep_out > 0: finds the terrain edges near each new foothold of
  // the guess x (height steps along and across the heading within 0.25 m) and keeps the foothold
  // on the guess's side of each, foothold_keep_out from it. Rows left unused are free. Returns
  // the rows placed; call before solving (the rows are inactive until then).
  const std::vector<FootholdKeepOut>& placeFootholdKeepOuts(const double* x);
  // With PlannerParams::foothold_keep_out_cross > 0: moves each new foothold of x that steps in
  // place before an edge ahead to foothold_keep_out + 2 cm past it (on the terrain; the swing's
  // apex re-centred) where the foot's place at the goal pose is at least that far ahead. Returns
  // how many were moved; call before placeFootholdKeepOuts.
  int crossPinnedFootholds(double* x) const;

  void setInitialStateTarget(const InitialStateTarget& target);
  const InitialStateTarget& initialStateTarget() const { return target_; }

  // Largest violation of the constraint bounds at x, and the group it is in.
  double maxViolation(const double* x, std::string* group = nullptr) const;
  // The worst violated row in words, for diagnosis: its group, and for range-of-motion rows the
  // foot and time (e.g. "range_of_motion LF t=0.850 s: 2475"); *worst and *group as maxViolation
  // gives them, from the same evaluation.
  std::string describeWorstViolation(const double* x, double* worst = nullptr, std::string* group = nullptr) const;
  // The largest violation relative to a limit per group (by name; other groups: default_limit):
  // <= 1 when every group is within its limit. *group, *violation: where, and the absolute value.
  double relativeViolation(const double* x, const std::vector<std::pair<std::string, double>>& group_limits,
                           double default_limit, std::string* group = nullptr, double* violation = nullptr) const;

 private:
  struct Impl;
  // The row of the largest bound violation at x (-1 when feasible); *worst its value, *group its group.
  int worstRow(const double* x, double* worst, std::string* group) const;
  std::unique_ptr<Impl> impl_;
  std::shared_ptr<const ProblemLayout> layout_;
  Task task_;
  InitialStateTarget target_;
  int num_rows_ = 0;
  std::vector<RowGroup> groups_;
  std::vector<int> jac_rows_, jac_cols_;
  std::vector<int> hess_rows_, hess_cols_;
};

}  // namespace stride::planner
