#pragma once
// A planning task: where the robot is (base and feet, each foot's current phase and the time it
// has spent in it), where it should go (SE(2) goal), on what terrain, over what horizon, and the
// gait timing the initializer starts from. Time 0 is t_0,H, the start of the base horizon.

#include <stride/planner/model.hpp>
#include <stride/terrain/terrain.hpp>

#include <array>

namespace stride::planner {

struct BaseState {
  Vec3 position = Vec3::Zero();          // CoM, world
  Vec3 euler = Vec3::Zero();             // roll, pitch, yaw (ZYX: R = Rz(yaw) Ry(pitch) Rx(roll))
  Vec3 linear_velocity = Vec3::Zero();   // world
  Vec3 angular_velocity = Vec3::Zero();  // world
};

enum class FootPhase { kStance, kSwing };

struct FootState {
  Vec3 position = Vec3::Zero();  // foot sphere centre, world
  Vec3 velocity = Vec3::Zero();  // world (swing)
  FootPhase phase = FootPhase::kStance;
  double time_in_phase = 0.0;    // s spent in the current phase at t = 0 (>= 0)
  // Swing at t = 0 only: this swing is kept fixed (not re-optimized). It lasts swing_duration in
  // total and lands at touchdown_xy; the planner optimizes the stance-swing-stance after it.
  double swing_duration = 0.0;
  Vec2 touchdown_xy = Vec2::Zero();
};

struct Goal {
  double x = 0.0, y = 0.0, yaw = 0.0;  // CoM position and heading at the end of the base horizon
  bool stop = true;                    // also require zero base velocity there
  // The whole base state at the end instead (a receding-horizon segment bounded by dynamic states,
  // the paper's mid-motion final state chi_f of Fig. 4b / Fig. 7): besides x, y, yaw also the
  // CoM height, roll, pitch, the linear velocity (world) and the Euler rates. Not with stop.
  bool pin_final_state = false;
  double z = 0.0, roll = 0.0, pitch = 0.0;
  Vec3 linear_velocity = Vec3::Zero();
  Vec3 euler_rate = Vec3::Zero();  // d(roll, pitch, yaw)/dt
};

// Periodic gait of the heuristic initializer (Sec. III-B): stance + swing = (1 - c) horizon,
// duty d = stance / cycle; foot i lifts off first at offsets[i] * horizon (for a foot in stance
// at t = 0; a foot in swing lands first).
struct GaitTiming {
  double duty_factor = 0.5;
  double cycle_factor = 0.5;
  std::array<double, kNumFeet> offsets{0.25, 0.5, 0.5, 0.25};
  double swing_height = 0.08;  // apex above the higher end of the step, m
};

struct Task {
  BaseState start;
  std::array<FootState, kNumFeet> feet;
  Goal goal;
  terrain::TerrainPtr terrain;
  double horizon = 1.2;  // s, dT_H
  GaitTiming gait;

  // Throws std::invalid_argument naming what is wrong (NaN, zero horizon, foot below terrain...).
  void validate(const PlannerModel& model, const PlannerParams& params) const;
};

}  // namespace stride::planner

namespace stride::planner {

// A robot standing still at the nominal stance on the terrain: CoM at (x, y) heading yaw, feet at
// their nominal positions projected onto the terrain, all in stance for `time_in_stance` s.
Task standingTask(const PlannerModel& model, terrain::TerrainPtr terrain, double x, double y, double yaw,
                  double time_in_stance = 0.0);

}  // namespace stride::planner
