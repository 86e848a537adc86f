#pragma once
// Data the whole-body controller reads and writes each tick. Fixed-size only: a tick never
// allocates. Generalized coordinates follow MuJoCo's free joint convention, in stride order:
//   q  = [base position (world, 3), base quaternion w x y z (4), joints (12, stride order)]
//   v  = [base linear velocity (world, 3), base angular velocity (base frame, 3), joints (12)]
// which is also how robot_state_t carries them.

#include <stride/robot/robot_description.hpp>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <cstdint>

namespace stride::wbc {

inline constexpr int kNumLegs = robot::kNumLegs;
inline constexpr int kNumJoints = robot::kNumJoints;
inline constexpr int kNumDofs = 6 + kNumJoints;           // 18
inline constexpr int kNumForces = 3 * kNumLegs;           // 12
inline constexpr int kNumQpVariables = kNumDofs + kNumForces;  // 30

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using JointVector = robot::JointVector;
using DofVector = Eigen::Matrix<double, kNumDofs, 1>;
using FootArray = std::array<Vec3, kNumLegs>;
// FootArray{} leaves its vectors uninitialized (Eigen's default constructor): use this.
inline FootArray zeroFeet() {
  FootArray a;
  for (Vec3& v : a) v.setZero();
  return a;
}
using ContactFlags = std::array<bool, kNumLegs>;

// The measured state the controller acts on (from the HAL's sensor frame).
struct WbcState {
  double time = 0.0;                                  // s, runtime clock
  Vec3 base_pos = Vec3::Zero();                       // world
  Eigen::Quaterniond base_quat = Eigen::Quaterniond::Identity();  // base -> world
  Vec3 base_lin_vel = Vec3::Zero();                   // world
  Vec3 base_ang_vel = Vec3::Zero();                   // base frame
  JointVector q = JointVector::Zero();
  JointVector qd = JointVector::Zero();
  ContactFlags foot_contact{};                        // measured contact
};

// What the controller tracks at one instant: the MPC's plan sampled at the tick's time, or a
// stand / scripted reference. Everything in the world frame.
struct WbcReference {
  Vec3 base_pos = Vec3::Zero();
  Vec3 base_lin_vel = Vec3::Zero();
  Vec3 base_lin_acc = Vec3::Zero();
  Eigen::Quaterniond base_quat = Eigen::Quaterniond::Identity();
  Vec3 base_ang_vel = Vec3::Zero();   // world frame
  Vec3 base_ang_acc = Vec3::Zero();   // world frame
  FootArray foot_pos = zeroFeet();        // foot sphere centres
  FootArray foot_vel = zeroFeet();
  FootArray foot_acc = zeroFeet();
  ContactFlags contact{};             // planned stance
  FootArray foot_force = zeroFeet();      // planned contact force on the robot, N
  FootArray contact_normal = zeroFeet();  // terrain normal under each foot (unit); zero = +z
  // Planned touchdown vertical speed (m/s, >= 0) a late foot keeps moving down with (Sec. III-F).
  std::array<double, kNumLegs> touchdown_speed{};
};

// Controller tuning. Acceleration-level PD gains (1/s^2, 1/s) and task weights.
struct WbcGains {
  double base_pos_kp = 150.0, base_pos_kd = 25.0;
  double base_rot_kp = 150.0, base_rot_kd = 25.0;
  double swing_kp = 600.0, swing_kd = 50.0;
  double w_base_lin = 100.0, w_base_rot = 100.0;
  double w_swing = 100.0;
  double w_force = 1e-3;        // per N^2
  double w_qdd_reg = 1e-4;      // regularization of all accelerations
  double friction_coeff = 0.6;  // |f_t1| + |f_t2| <= mu f_n (inside the sim's mu = 0.8 pyramid)
  double min_normal_force = 2.0;     // N, in stance
  double max_normal_force = 1000.0;  // N
  double torque_limit = 80.0;        // N m (also taken from the URDF, the smaller wins)
  // rad/s, |qd_des| is held below it. Not the URDF's 7.5 rad/s: the simulated trot's swings
  // command more (577 ticks of a 3 m trot); a flailing leg's target stays under stride_sim's
  // 100 rad/s rejection.
  double max_joint_speed_target = 50.0;
  double regain_min_speed = 0.15;    // m/s, contact regain descent when the plan gives none
  double regain_max_depth = 0.20;    // m below the planned touchdown before a late foot stops
  int stance_loss_ticks = 8;         // a stance foot without contact this many ticks becomes a late foot
  // Knee guard: a knee that straightens towards 0 rad (the leg's singularity, where ANYmal's
  // unlimited knee can flip to the other side and flail) is pushed back on its nominal side by a
  // joint-space task, fading in from knee_guard_start_rad to full weight at knee_guard_full_rad.
  double knee_guard_start_rad = 0.35, knee_guard_full_rad = 0.15;
  double knee_guard_kp = 400.0, knee_guard_kd = 40.0, w_knee_guard = 100.0;
  // Low-level joint PD sent with the feed-forward torque (about the predicted motion).
  double joint_kp = 0.0, joint_kd = 1.0;
  // QP sizing: false keeps one fixed-size problem (18 + 12 variables, non-stance forces pinned
  // to zero by equalities) and only updates it; true re-runs the setup when the stance set changes.
  bool reinit_on_contact_change = false;
  // The QP's work per tick is bounded (outer proximal x inner Newton iterations, ~8 us each):
  // a warm-started tick takes 2 (p50) to 8 (p99); problems that need hundreds (a robot that is
  // falling, a near-infeasible contact set) stole whole ticks from the 400 Hz loop (up to 6806
  // iterations, 52 ms). Past the cap the tick keeps the last good torques.
  int qp_max_iter = 10;     // outer
  int qp_max_iter_in = 10;  // inner, per outer
  double qp_eps_abs = 1e-6;
};

// One tick's result: the command for the robot side and what the QP found.
struct WbcOutput {
  JointVector tau = JointVector::Zero();     // N m, feed-forward
  JointVector q_des = JointVector::Zero();   // predicted joint positions after one tick
  JointVector qd_des = JointVector::Zero();
  JointVector kp = JointVector::Zero();
  JointVector kd = JointVector::Zero();
  DofVector qdd = DofVector::Zero();
  FootArray force = zeroFeet();              // contact forces chosen, world
  ContactFlags stance{};                     // feet the QP treated as stance
  bool solved = false;                       // QP converged this tick
  bool fallback = false;                     // previous torques reused
  bool joint_target_clamped = false;         // q_des / qd_des held inside the joint range / speed this tick
  int iterations = 0;
  double primal_residual = 0.0;
};

}  // namespace stride::wbc
