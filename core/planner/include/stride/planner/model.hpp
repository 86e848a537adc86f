#pragma once
// The planner's view of the robot and its tuning: a plain struct, filled from the
// RobotDescription by makePlannerModel() (robot_model.hpp) or directly by tests.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <string>

namespace stride::planner {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
inline constexpr int kNumFeet = 4;  // LF RF LH RH

// Range of motion of one foot (eq. 2): sum_k |u_k / scaling_k|^exponent_k <= 1 with u the foot
// position in the base frame minus nominal. Exponents must be >= 2 (C1 at u = 0).
struct Superquadric {
  Vec3 scaling{0.2, 0.12, 0.1};
  Vec3 exponent{4.0, 4.0, 4.0};
};

struct PlannerModel {
  // Single rigid body. The planner's base point r is the CoM; nominal feet are relative to it.
  double mass = 0.0;                        // kg
  Mat3 inertia_base = Mat3::Zero();         // kg m^2 about the CoM, base axes
  Vec3 com_base = Vec3::Zero();             // CoM in the base frame (to convert r to the base origin)
  std::array<Vec3, kNumFeet> nominal_foot;  // foot sphere centres relative to the CoM, base frame
  double nominal_height = 0.0;              // CoM height above the terrain at the nominal stance
  double foot_radius = 0.0;                 // m, stance foot centre = terrain + foot_radius
  double gravity = 9.81;
  std::array<Superquadric, kNumFeet> range_of_motion;
  // Hip (HFE joint) relative to the CoM, base frame, and thigh + shank length: what the leg-reach
  // rows bound (PlannerParams::leg_reach). The superquadric is a box about the nominal foot and
  // reaches past the leg where it is far forward and far down.
  std::array<Vec3, kNumFeet> hip{};
  std::array<double, kNumFeet> leg_length{};
  double friction = 0.6;                    // mu of the true cone
  double max_normal_force = 0.0;            // N per foot (0: 2 m g)

  // Throws std::invalid_argument naming the first bad field.
  void validate() const;
};

struct PlannerParams {
  double dt_base_poly = 0.1;     // s, base node spacing (paper: 0.1)
  double dt_dynamics = 0.1;      // s, SRBD constraint step
  double dt_range_of_motion = 0.05;  // finer than the dynamics: swings are short and leave the shape between samples otherwise
  // Phase-duration bounds (s).
  double min_stance = 0.10, max_stance = 2.0;
  double min_swing = 0.20, max_swing = 0.60;
  // Durations move at most this far from the task's gait timing. It keeps every constraint's
  // reach to a few polynomials, so the Jacobian pattern (and the KKT fill-in) stays small.
  double duration_window = 0.15;
  double lift_off_margin = 0.02;  // a stance foot at t0 lifts off at least this long after t0
  double apex_clearance = 0.05;   // apex above terrain (foot surface), m
  double max_apex_height = 0.12;  // apex at most this far above the terrain: a higher swing in the
                                  // same time needs leg accelerations the 80 N m joints cannot give
  double swing_clearance = 0.01;  // elsewhere in swing (sampled at the middle of each swing polynomial)
  // Where the terrain under a foot's swing region varies by more than swing_path_activation, the
  // swing is also sampled along its whole path against the terrain widened by the foot radius
  // plus swing_path_margin, and the apex bound counts from the higher foothold (swing_path.hpp).
  double swing_path_margin = 0.01;
  double swing_path_activation = 0.01;
  // Shank rows of those feet (swing_path.hpp): the knee sits this far from the foot in the
  // nominal stance (behind it on the front legs, ahead on the hind legs; 0.17 m, 0.30 m above),
  // the shank's collision cylinder has this radius. Off by default, on in the walking stack
  // (runtime/mpc/src/walking.cpp): with them the bench's trot_step_up_box converges to a plan
  // with a 185 N dynamics residual between samples (without: within test_solve's 128 N).
  bool shank_rows = false;
  double shank_knee_offset_xy = 0.17;
  double shank_knee_offset_z = 0.30;
  double shank_radius = 0.02;
  // m/s^2: a flat trot's 8 cm swings need ~21. At 40 the plans of trot_step_up_box leave a 187 N
  // dynamics residual between samples (test_planner_solve allows 128) and trot_2.4s_step_0.2m
  // takes 199 of its 200 iterations; at 60 they pass (the walking stack sets 40, see walking.cpp).
  double swing_path_max_vertical_acceleration = 60.0;
  double max_touchdown_speed = 0.5;  // m/s downward allowed at touchdown (Sec. III-F); 0: vz = 0
  double max_pitch_roll = 1.0;    // rad, bound on roll and pitch (Euler singularity at pi/2)
  // > 0: at every range-of-motion sample also |foot - hip| <= leg_reach * leg_length (base
  // frame, PlannerModel::hip), the group "leg_reach". The range of motion's box let a front foot
  // stepping down a 0.20 m step plan 0.73 m below its hip, where the leg reaches 0.63 m. 0: off.
  double leg_reach = 0.0;
  // > 0: each new foothold is kept this far (m, foothold centre to the edge line) on its side of
  // the terrain edges near it, as linear rows (group "foothold_keep_out", 4 per foot), placed
  // from the guess by TrajectoryProblem::placeFootholdKeepOuts. The slope cost alone let walk
  // footholds on stair-step courses come 2.4 cm from an edge. 0: off (no rows; the walk's preset
  // sets 0.05, with foothold_keep_out_cross 0.03 and foothold_keep_out_riser 0.92).
  double foothold_keep_out = 0.0;
  // > 0: an edge on the knee's side of a new foothold (ahead of a hind foot, behind a front foot:
  // the knees point inwards) that rises by dh away from it keeps the foothold
  // max(foothold_keep_out, foothold_keep_out_riser * dh + shank_radius) from it: the shank leans
  // over such a riser (walk on stair-step course 1: LH's shank on the first riser's top edge).
  // 0.92 is the shank rows' 0.22 / 0.24 m knee offset. 0: the plain margin for every edge.
  double foothold_keep_out_riser = 0.0;
  // > 0 (with foothold_keep_out): a new foothold guessed within this distance of the foot's
  // current foothold (a step in place) with an edge ahead of it along the heading within 0.25 m
  // is moved past that edge in the guess (TrajectoryProblem::crossPinnedFootholds), so the rows
  // keep it there: the guess's side alone pinned hind feet before a riser while the base went
  // on (walk on stair-step courses 1 and 7: steps in place until the shank hit the riser). 0: off.
  double foothold_keep_out_cross = 0.0;
  int force_polys_per_stance = 3; // 3 free nodes per stance (2 mid-motion), zero at contact switches
  // Costs.
  double w_force = 0.05;          // |f/(m g)|^2 per force node
  double w_force_rate = 0.0005;   // |df/dt/(m g)|^2 per force node
  double w_base_angular_rate = 0.01;  // |d theta/dt|^2 per base node
  double w_base_linear_rate = 0.01;   // |dr/dt - v_ref|^2 per base node (v_ref: straight line to the goal)
  double w_foothold = 1.0;        // Terrain::footholdCost per stance foothold
  // Off by default: measured to move the trot to a local optimum with twice the dynamics residual
  // between samples and more iterations (stride_plan --param w_base_height=0.1 to try).
  double w_base_height = 0.0;     // (z - z_ref)^2 per base node, z_ref: nominal height over the terrain, start to goal
  double w_base_attitude = 0.0;   // roll^2 + pitch^2 per base node
  // |P2_xy - nominal_xy(goal pose)|^2 per foot: keeps the last footholds under the hips instead
  // of at the edge of the range of motion. Off by default: at 1.0 the trot needs > 100 iterations
  // (29 without), at 10 no case converges within its cap (measured with stride_plan --param).
  double w_foothold_nominal = 0.0;
  bool inner_friction_pyramid = true;  // pyramid mu/sqrt(2): inside the true cone

  void validate() const;
};

// Sets the field called `name` (as spelled in PlannerParams) to `value`; throws
// std::invalid_argument for an unknown name or a non-finite value.
void setParam(PlannerParams& params, const std::string& name, double value);

}  // namespace stride::planner
