#pragma once
// A solved (or guessed) trajectory: the raw variable vector with the layout that reads it.
// Sampling never allocates, so a controller may call it in its loop.

#include <stride/planner/problem.hpp>

#include <array>
#include <memory>
#include <vector>

namespace stride::planner {

struct PlanSample {
  double t = 0.0;  // s since t_0,H
  Vec3 base_position = Vec3::Zero();  // CoM, world
  Vec3 base_euler = Vec3::Zero();     // roll, pitch, yaw
  Vec3 base_linear_velocity = Vec3::Zero();
  Vec3 base_angular_velocity = Vec3::Zero();  // world
  Vec3 base_linear_acceleration = Vec3::Zero();
  Vec3 base_angular_acceleration = Vec3::Zero();  // world
  std::array<Vec3, kNumFeet> foot_position, foot_velocity, foot_acceleration;  // world
  std::array<Vec3, kNumFeet> foot_force;  // N, world, exerted by the ground on the foot
  std::array<bool, kNumFeet> contact{};
};

// Per foot: when its window starts, when it lifts off and when it lands (s since t_0,H).
struct FootSchedule {
  bool starts_in_swing = false;
  double window_start = 0.0;  // first stance begins (touchdown of the fixed swing, or earlier than 0)
  double lift_off = 0.0;
  double touchdown = 0.0;
  Vec3 stance1 = Vec3::Zero(), stance2 = Vec3::Zero();  // footholds
};

class Solution {
 public:
  Solution() = default;
  Solution(std::shared_ptr<const ProblemLayout> layout, std::vector<double> variables);

  bool valid() const { return layout_ != nullptr; }
  double horizon() const { return layout_->horizon; }
  // t is clamped to [0, horizon].
  PlanSample sample(double t) const;
  FootSchedule schedule(int foot) const;
  const std::vector<double>& variables() const { return x_; }
  const ProblemLayout& layout() const { return *layout_; }
  const std::shared_ptr<const ProblemLayout>& layoutPtr() const { return layout_; }

 private:
  std::shared_ptr<const ProblemLayout> layout_;
  std::vector<double> x_;
};

// Physical checks of a solution at a time step finer than the constraint grid.
struct PhysicsReport {
  int samples = 0;
  double max_linear_residual = 0.0;    // N, |m r'' + m g z - sum f|
  double max_angular_residual = 0.0;   // N m, |I w' + w x I w - sum (p - r) x f|
  double rms_linear_residual = 0.0, rms_angular_residual = 0.0;
  double max_friction_violation = 0.0; // N, max(0, -f_n, |f_t| - mu f_n) in contact
  double max_stance_slip = 0.0;        // m, foot displacement within one stance
  double max_stance_height_error = 0.0;  // m, |p_z - h(p_xy) - radius| in contact
  double max_swing_force = 0.0;        // N, |f| out of contact
  double max_swing_penetration = 0.0;  // m, max(0, h + radius - p_z) out of contact
  double max_range_of_motion = 0.0;    // max superquadric value (<= 1 inside)
};
PhysicsReport checkPhysics(const Solution& solution, double dt);

}  // namespace stride::planner
