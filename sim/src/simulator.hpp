#pragma once
// The physics side of stride_sim: scene from a scenario, initial pose, one 2.5 ms control tick
// (5 substeps of 0.5 ms, the joint PD evaluated every substep like a drive's inner loop),
// command validation, sensor frame with seeded noise, pushes, the fall check and the
// trajectory digest. No LCM, no clocks: the caller (main.cpp) decides when a tick runs.

#include <stride/robot/mujoco_model.hpp>
#include <stride/scenario/scenario.hpp>
#include <stride_lcm/joint_command_t.hpp>
#include <stride_lcm/robot_state_t.hpp>

#include <array>
#include <deque>
#include <cstdint>
#include <optional>
#include <vector>
#include <string>

namespace stride::sim {

enum class InitialPose { Stand, Crouch };

struct SimOptions {
  InitialPose initial = InitialPose::Stand;
  bool noise = true;                        // scenario noise (if the scenario has any)
  std::optional<std::uint64_t> seed;        // overrides the scenario's noise seed
  double damping_kd = 3.0;                  // N m s / rad, MODE_DAMPING and watchdog
  double torque_limit = 80.0;               // N m, |tau| clamp
  double contact_force_threshold = 1.0;     // N, foot_contact when the normal force exceeds it
  double crouch_base_height = 0.30;         // m above the terrain for --initial crouch
  int substeps = 5;                         // per control tick
  // Terrain boxes farther than this from the base (2D, to the box's footprint) are left out of
  // collision detection: MuJoCo 2.2's broadphase costs about 0.4 us per colliding geom and
  // substep, which made a 660-box stepping course run 12x slower. The robot reaches < 1.1 m.
  double terrain_activation_radius = 1.5;   // m
  // Command limits (out_of_limits): |tau_ff| above the torque limit, gains above these, q_des
  // farther than q_margin outside the URDF's joint range (where kp > 0), |qd_des| above qd_max.
  double max_kp = 1000.0;                   // N m / rad
  double max_kd = 100.0;                    // N m s / rad
  double q_margin = 0.1;                    // rad
  double qd_max = 100.0;                    // rad/s
  // A command seq more than this above the last accepted one is rejected (seq_jump): one bad
  // or forged message with a huge seq would otherwise lock out the real stream for good.
  std::int64_t max_seq_jump = 24000;        // one minute of 400 Hz commands
  // Debug only (stride_hal_check's negative tests): accept commands whatever their values
  // (state_seq and seq checks stay).
  bool debug_skip_value_checks = false;
};

enum class CommandVerdict { Accepted, WrongStateSeq, OutOfOrder, NonFinite, BadMode, BadGain, OutOfLimits, SeqJump };
const char* verdictName(CommandVerdict v);

struct FallStatus {
  bool fell = false;
  std::string reason;  // "base_low" | "tilt" | "body_contact:<geom>"
  double time_s = 0.0;
  // body_contact: where the body touched the terrain (world, m) and the terrain geom's name or id.
  double contact_pos[3] = {0.0, 0.0, 0.0};
  std::string contact_with;
};

class Simulator {
 public:
  Simulator(const robot::RobotDescription& description, const scenario::Scenario& scenario, const SimOptions& options);

  // Checks a command: it must answer a state with seq in [min_state_seq, max_state_seq]
  // (lockstep: exactly the current one), have a seq above the last accepted one, a known mode,
  // finite numbers and non-negative gains. Does not apply it.
  CommandVerdict validate(const stride_lcm::joint_command_t& cmd, std::int64_t min_state_seq,
                          std::int64_t max_state_seq) const;
  // Validates; on Accepted the command becomes the one the following ticks apply.
  CommandVerdict accept(const stride_lcm::joint_command_t& cmd, std::int64_t min_state_seq,
                        std::int64_t max_state_seq);
  // The command for the next tick: joint damping (watchdog or MODE_DAMPING).
  void holdDamping();
  // Fault injection (scenario faults.command_delay_ms): an accepted command answering state n
  // takes effect at the first tick from state n + ticks on (0: at once). Deterministic in lockstep.
  void setCommandDelayTicks(int ticks) { delay_ticks_ = ticks; }
  int commandDelayTicks() const { return delay_ticks_; }
  std::int64_t commandsDelayed() const { return commands_delayed_; }

  // Advances one control tick with the held command (or damping); seq and sim time advance.
  void tick();

  // The state at the current tick (seq(), simTime()), sensors with noise, ground-truth base.
  const stride_lcm::robot_state_t& state() const { return state_; }
  std::int64_t seq() const { return seq_; }
  double simTime() const { return static_cast<double>(seq_) * period_; }
  double period() const { return period_; }

  const FallStatus& fall() const { return fall_; }
  std::uint64_t digest() const { return digest_; }
  int pushesApplied() const { return pushes_applied_; }
  bool dampingHeld() const { return damping_; }

  const robot::MujocoModel& model() const { return model_; }
  const mjData* data() const { return data_.get(); }
  const scenario::Scenario& scenario() const { return scenario_; }

 private:
  void placeInitialPose();
  void computeTorques();
  void applyPushes(double t);
  void updateState();
  void updateFall();
  void digestQpos();
  void updateActiveTerrain();

  const robot::RobotDescription& description_;
  scenario::Scenario scenario_;
  SimOptions options_;
  robot::MujocoModel model_;
  robot::MjDataPtr data_;
  scenario::Rng noise_rng_;
  double period_ = 0.0025;

  std::int64_t seq_ = 0;
  std::int64_t last_cmd_seq_ = -1;
  bool has_cmd_seq_ = false;
  stride_lcm::joint_command_t cmd_{};
  bool damping_ = true;
  int delay_ticks_ = 0;
  std::deque<stride_lcm::joint_command_t> delayed_;
  std::int64_t commands_delayed_ = 0;
  robot::JointVector tau_ = robot::JointVector::Zero();
  std::vector<bool> push_started_;
  struct TerrainFootprint {
    int geom;
    double min_x, max_x, min_y, max_y;
  };
  std::vector<TerrainFootprint> terrain_;
  int pushes_applied_ = 0;
  stride_lcm::robot_state_t state_{};
  FallStatus fall_;
  std::uint64_t digest_ = 0xcbf29ce484222325ull;  // FNV-1a 64 offset basis
};

// Roll and pitch (ZYX Euler) of a quaternion w x y z, radians.
void rollPitchYaw(const double quat_wxyz[4], double* roll, double* pitch, double* yaw);

}  // namespace stride::sim
