#pragma once
// LMTR's task vector x and segment vector tau over the planner's 1.2 s problem (paper Sec. III-C,
// IV-A), both robot-relative: positions relative to the start CoM (horizontal) and the terrain
// under it (vertical), rotated into the start heading; yaw relative to the start yaw.
//
// x = (chi0, gamma[, o_i, o_i+1]), R^27 on flat ground, R^35 with two terrain features:
//   chi0 (24): roll, pitch; base linear and angular velocity (3 + 3); per foot LF RF LH RH its
//              position relative to the CoM (3) and a phase clock (1): +time in stance, or
//              -(time left in the swing) for a foot in swing;
//   gamma (3): the SE(2) goal, further ahead than the segment's end (dx, dy, dyaw);
//   o (4 each): the two nearest terrain edges ahead: a point of the edge (dx, dy), the height
//              change across it, the edge normal's yaw (relative). Fewer than two: padded with
//              an edge 3 m ahead of no height (no obstacle).
// tau (R^356) = the planner's variable vector for a 1.2 s horizon (13 base nodes of 12 values;
//   per foot T_stance1, T_swing, P1, apex, apex vxy, touchdown vz, P2, then 6 force slots of
//   (f, df/dt)/(m g): stance 1's then stance 2's 3 free nodes), in the relative frame. A foot in
//   swing at t = 0 has only 2 free nodes in stance 1: its third slot is 0 and ignored.
//   (The paper's tau is R^312 with a slightly different force parametrization.)

#include <stride/planner/problem.hpp>
#include <stride/planner/solution.hpp>

#include <Eigen/Core>

#include <string>
#include <vector>

namespace stride::lmtr {

enum class TaskKind { kFlat, kTerrain };
const char* taskKindName(TaskKind kind);
TaskKind parseTaskKind(const std::string& name);  // "flat" | "terrain", else std::invalid_argument

inline constexpr int kChiDim = 24;
inline constexpr int kGammaDim = 3;
inline constexpr int kFeatureDim = 4;
inline constexpr int kNumFeatures = 2;
inline constexpr int kSegmentBaseNodes = 13;
inline constexpr int kForceSlots = 6;
inline constexpr int kFootTauDim = planner::foot_var::kForces + 6 * kForceSlots;  // 50
inline constexpr int kTauDim = planner::base_var::kStride * kSegmentBaseNodes + planner::kNumFeet * kFootTauDim;
inline constexpr double kSegmentHorizon = 1.2;
inline constexpr double kNoFeatureDistance = 3.0;

int xDim(TaskKind kind);  // 27 or 35
std::vector<std::string> xFieldNames(TaskKind kind);
std::vector<std::string> tauFieldNames();

struct Pose2 {
  double x = 0.0, y = 0.0, yaw = 0.0;
};

// A terrain edge (paper: o_i): a point on it, the height change crossing it along its normal,
// and the normal's yaw (world). Perception extracts them from the elevation map.
struct TerrainFeature {
  double x = 0.0, y = 0.0;
  double height_change = 0.0;
  double yaw = 0.0;
};

// Robot-relative frame of a task.
struct RelativeFrame {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // (CoM x, CoM y, terrain height there)
  double yaw = 0.0;
  static RelativeFrame ofTask(const planner::Task& task);
  Eigen::Vector3d pointToLocal(const Eigen::Vector3d& p) const;
  Eigen::Vector3d pointToWorld(const Eigen::Vector3d& p) const;
  Eigen::Vector3d vectorToLocal(const Eigen::Vector3d& v) const;
  Eigen::Vector3d vectorToWorld(const Eigen::Vector3d& v) const;
};

// Wraps an angle to (-pi, pi].
double wrapAngle(double a);

// x of a task; features: the nearest first (only the first two are used; ignored for kFlat).
void encodeTask(const planner::Task& task, const Pose2& gamma, const std::vector<TerrainFeature>& features,
                TaskKind kind, Eigen::Ref<Eigen::VectorXd> x);

// Throws std::invalid_argument unless the layout is the one tau describes (1.2 s horizon with 13
// base nodes, 3 force polynomials per stance).
void requireSegmentLayout(const planner::ProblemLayout& layout);

// tau of a solution (or guess) in the relative frame of its task.
void encodeSegment(const planner::Solution& solution, const RelativeFrame& frame, Eigen::Ref<Eigen::VectorXd> tau);

// tau -> the variable vector of `layout` (size layout.num_variables).
std::vector<double> decodeSegment(const Eigen::Ref<const Eigen::VectorXd>& tau, const RelativeFrame& frame,
                                  const planner::ProblemLayout& layout);

// The segment's final base pose (world), the goal the planner's problem is given (Fig. 7:
// LMTR supplies the mid-motion final state).
planner::Goal segmentGoal(const Eigen::Ref<const Eigen::VectorXd>& tau, const RelativeFrame& frame);
// The segment's whole final base state as the goal (Goal::pin_final_state: pose, height, roll,
// pitch, velocity, Euler rates; the paper's chi_f, a receding-horizon segment bounded by dynamic
// states). An expert's segment is optimal for exactly this problem (principle of optimality), but
// the decoded one has fewer free coordinates to absorb its errors: Fig. 7 ratio 0.660 against
// 0.545 with segmentGoal on 720 held-out cycles (models/README.md, session 13).
planner::Goal segmentFinalState(const Eigen::Ref<const Eigen::VectorXd>& tau, const RelativeFrame& frame);

// Gait timing whose nominal schedule is the segment's: each foot's offset is its lift-off time,
// the duty factor gives the mean swing duration. The planner keeps phase durations within
// params.duration_window of this nominal timing, so the contact timing of a problem is set here.
planner::GaitTiming segmentGait(const Eigen::Ref<const Eigen::VectorXd>& tau, const planner::Task& task,
                                const planner::GaitTiming& base);

// Delays lift-offs of `task.gait` (in place) so that every foot's first swing in the horizon has
// at least two other feet on the ground throughout (a decoded timing, or one continued from an
// earlier plan, can otherwise schedule a flight phase the forces cannot carry), with at least
// `double_support` s between a touchdown and a lift-off it had to wait for. Feet are taken in
// order of lift-off; the earliest keep theirs. Returns the number of lift-offs moved.
int repairGaitOverlaps(planner::Task* task, double double_support = 0.05);

// The receding-horizon task that follows `solution` after `t` seconds, if it were tracked
// exactly: base state and each foot's phase, time in phase (and for a swing, its position,
// velocity, remaining duration, landing point) sampled from the solution. Terrain, horizon and
// gait come from `previous`; the goal is the caller's to set.
planner::Task shiftedTask(const planner::Solution& solution, double t, const planner::Task& previous);

}  // namespace stride::lmtr
