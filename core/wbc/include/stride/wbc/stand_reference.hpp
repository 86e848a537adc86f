#pragma once
// References without a planner: stand up from wherever the robot starts (a crouch, say) to the
// nominal standing height over the feet, hold it, and optionally sway the base (scripted
// lateral and yaw sines, the scenario's `base_motion`). All feet stay in stance.

#include <stride/robot/robot_description.hpp>
#include <stride/wbc/types.hpp>

namespace stride::wbc {

// Sinusoids of one frequency about the held posture (the scenario's base_motion: sway).
struct BaseSway {
  double lateral_amplitude_m = 0.0;   // along the base's initial left axis
  double yaw_amplitude_rad = 0.0;
  double frequency_hz = 0.0;
  double start_time_s = 0.0;          // runtime clock; the onboard starts it after the stand-up
  double pitch_amplitude_rad = 0.0;
  double height_amplitude_m = 0.0;
  double duration_s = 0.0;            // 0 = until the end
  bool active() const {
    return frequency_hz > 0.0 && (lateral_amplitude_m != 0.0 || yaw_amplitude_rad != 0.0 ||
                                  pitch_amplitude_rad != 0.0 || height_amplitude_m != 0.0);
  }
};

struct StandMotion {
  double stand_up_duration_s = 1.0;   // min-jerk from the start pose to the nominal pose
  double base_height_m = 0.0;         // above the feet's ground; 0 = the description's nominal
  BaseSway sway;
};

class StandReference {
 public:
  StandReference(const robot::RobotDescription& description, const StandMotion& motion);

  // Captures the start pose and the feet (world, sphere centres) at time t0.
  void start(double t0, const WbcState& state, const FootArray& feet_world);
  bool started() const { return started_; }

  // The reference at time t (>= t0). No allocation.
  void sample(double t, WbcReference* ref) const;

  // The held posture after the stand-up (before any sway).
  const Vec3& nominalBasePos() const { return target_pos_; }
  const Eigen::Quaterniond& nominalBaseQuat() const { return target_quat_; }
  double settledAfter() const { return t0_ + motion_.stand_up_duration_s; }

 private:
  StandMotion motion_;
  double mass_ = 0.0;
  double foot_radius_ = 0.0;
  double nominal_height_ = 0.0;
  bool started_ = false;
  double t0_ = 0.0;
  Vec3 start_pos_ = Vec3::Zero();
  Eigen::Quaterniond start_quat_ = Eigen::Quaterniond::Identity();
  Vec3 target_pos_ = Vec3::Zero();
  Eigen::Quaterniond target_quat_ = Eigen::Quaterniond::Identity();
  double yaw0_ = 0.0;
  FootArray feet_ = zeroFeet();
};

}  // namespace stride::wbc
