#pragma once
// Swing clearance along the whole swing where the terrain is uneven (issue #6: the trot's front
// swing caught the riser of a 0.20 m step). The problem's own clearance rows check the apex and
// the middle of each swing polynomial against the height under those points, and bound the apex
// to max_apex_height above the ground under it, so a swing whose apex lies before a step could
// not get above it. For every foot whose swing region holds terrain changes these rows add:
//  - samples along both swing polynomials, the foot centre above the terrain widened by the
//    foot sphere plus a margin (Terrain::clearanceSample): they keep the sphere off risers and
//    corners between the three old samples;
//  - the apex at most max_apex_height above the highest of the ground under it and the two
//    footholds (a smooth maximum), which replaces the old row's upper bound for these feet;
//  - per swing polynomial, the vertical acceleration its rise or drop needs, 6 dz / T^2, at most
//    swing_path_max_vertical_acceleration: a swing onto a 0.20 m step in the 0.2 s minimum
//    asked ~100 m/s^2 of the leg, the WBC could not give it and the stance feet slipped.
//  - the shank: points part way from the foot to the knee above the terrain widened by the shank,
//    at the touchdown foothold and along the swing. ANYmal's knees point inwards, so a front
//    shank trails behind its foot and a hind shank leans ahead of it; a front foot set down
//    just past a drop, or a hind foot close below a riser, put the shank on the edge (issue #6:
//    the walk's shanks hit the step). The knee offset is the nominal stance's, in the heading
//    the robot has at t = 0 (PlannerParams::shank_knee_offset_*).
// Feet over flat ground get no rows, so flat problems are unchanged.

#include <stride/planner/problem.hpp>

#include "jac_writer.hpp"

#include <Eigen/Core>

#include <array>
#include <vector>

namespace stride::planner::detail {

class SwingPathRows {
 public:
  // goal_footholds: the nominal footholds under the goal pose (where the swings head for).
  void build(const ProblemLayout& L, const Task& task, const std::array<Vec2, kNumFeet>& goal_footholds);
  int numRows() const { return num_rows_; }
  bool active(int foot) const { return active_[static_cast<size_t>(foot)]; }
  // Bounds of the rows [0, numRows()).
  void bounds(double* lower, double* upper) const;
  // Rows at row0.. of g; Jacobian entries through w (same order in every mode).
  void eval(const ProblemLayout& L, const double* x, int row0, double* g, JacWriter* w) const;
  // Adds sum_r lambda[r] * Hessian(row r) to each foot's local block (full symmetric storage).
  void addHessian(const ProblemLayout& L, const double* x, const double* lambda,
                  std::array<Eigen::MatrixXd, kNumFeet>* Hff) const;

  // Samples per swing polynomial at these fractions of it (the old rows sit at 0.5).
  static constexpr std::array<double, 4> kFractions{0.2, 0.4, 0.6, 0.8};
  static constexpr int kPathRows = 2 * static_cast<int>(kFractions.size());
  // Shank points at these fractions of the foot-knee offset: on the touchdown foothold, and on
  // every path sample.
  static constexpr std::array<double, 2> kShankFootholdFractions{0.3, 0.6};
  static constexpr double kShankPathFraction = 0.45;
  static constexpr int kShankRows = static_cast<int>(kShankFootholdFractions.size()) + kPathRows;
  // + apex height, + 2 accelerations, + the shank's when on.
  int rowsPerFoot(int foot) const { return kPathRows + 3 + (shank(foot) ? kShankRows : 0); }
  bool shank(int foot) const { return shank_on_ && active(foot); }

 private:
  std::array<bool, kNumFeet> active_{};
  int num_rows_ = 0;
  double radius_ = 0.0;       // foot sphere
  double widen_ = 0.0;        // terrain widening for the samples: radius + margin
  double clearance_ = 0.0;    // samples' lower bound
  double max_apex_ = 0.0;     // apex row's upper bound
  double max_acc_ = 0.0;      // vertical acceleration bound
  bool shank_on_ = false;     // shank rows for every foot with path rows (PlannerParams::shank_rows)
  double shank_widen_ = 0.0;  // terrain widening for the shank points: shank radius + margin
  double shank_radius_ = 0.0;
  std::array<Vec3, kNumFeet> knee_offset_{};  // foot to knee, world
};

}  // namespace stride::planner::detail
