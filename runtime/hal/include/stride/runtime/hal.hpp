#pragma once
// The hardware abstraction layer: `read` a fixed-size sensor frame, `write` a fixed-size command
// frame. Its implementation speaks LCM (lcm_hal.hpp); the peer is the simulator or a robot driver.
// Frames are checked on the way in: malformed, non-finite, out-of-range, duplicate, out-of-order,
// jumping, time-regressed or stale frames are rejected and counted by reason; nothing of them
// reaches the controller.

#include <stride/runtime/clock.hpp>

#include <array>
#include <cstdint>

namespace stride::runtime {

inline constexpr int kHalJoints = 12;
inline constexpr int kHalLegs = 4;

struct SensorFrame {
  std::int64_t seq = -1;
  std::int64_t utime = 0;  // sender time, us (sim time in lockstep)
  std::array<double, kHalJoints> joint_pos{}, joint_vel{}, joint_tau{};
  std::array<double, 4> imu_quat{1, 0, 0, 0};
  std::array<double, 3> imu_gyro{}, imu_acc{};
  std::array<double, 3> base_pos{};
  std::array<double, 4> base_quat{1, 0, 0, 0};  // w x y z
  std::array<double, 3> base_lin_vel{};         // world
  std::array<double, 3> base_ang_vel{};         // base frame
  std::array<bool, kHalLegs> foot_contact{};
  std::array<double, kHalLegs> foot_contact_force{};
  Nanos received = 0;  // runtime clock at reception
};

struct CommandFrame {
  enum class Mode : std::int8_t { Damping = 0, TorquePd = 1 };
  std::int64_t state_seq = -1;  // the sensor frame this answers (lockstep handshake)
  Mode mode = Mode::Damping;
  std::array<double, kHalJoints> tau_ff{}, q_des{}, qd_des{}, kp{}, kd{};
};

enum class RejectReason : int {
  Malformed = 0,     // could not be decoded
  NonFinite,         // NaN or Inf anywhere
  Duplicate,         // seq equal to the last accepted
  OutOfOrder,        // seq below the last accepted
  UnexpectedSeq,     // strict sequence (lockstep): seq != last + 1
  TimeRegression,    // higher seq but an earlier utime
  Stale,             // older than max_age against the runtime clock
  OutOfRange,        // a value no robot reports (FrameRanges): a corrupted or forged frame
  SeqJump,           // seq more than max_seq_jump above the last accepted
  TimeJump,          // utime more than max_utime_jump above the last accepted
  kCount
};
inline constexpr int kNumRejectReasons = static_cast<int>(RejectReason::kCount);
const char* rejectReasonName(RejectReason r);  // "malformed", "non_finite", ...

struct HalCounters {
  std::int64_t accepted = 0;
  std::array<std::int64_t, kNumRejectReasons> rejected{};
  std::int64_t seq_gaps = 0;        // frames missing between accepted ones (real time)
  std::int64_t commands_sent = 0;
  std::int64_t write_errors = 0;
  std::int64_t rejectedTotal() const {
    std::int64_t n = 0;
    for (auto r : rejected) n += r;
    return n;
  }
};

// Bounds no real state comes near; generous so that only corrupted or forged frames hit them.
struct FrameRanges {
  double joint_pos = 12.6;        // rad (the HFE/KFE range is +-3 pi)
  double joint_vel = 200.0;       // rad/s
  double joint_tau = 1000.0;      // N m
  double quat_norm_tolerance = 0.1;  // | |q| - 1 |, imu and base
  double gyro = 100.0;            // rad/s
  double acc = 2000.0;            // m/s^2
  double base_pos = 1e5;          // m
  double base_lin_vel = 100.0;    // m/s
  double base_ang_vel = 100.0;    // rad/s
  double contact_force = 1e5;     // N, and >= 0
};

struct FrameCheckOptions {
  bool strict_sequence = false;  // lockstep: after the first frame, seq must be last + 1
  Nanos max_age = 0;             // > 0: reject frames older than this (utime vs runtime clock)
  // One corrupted or forged frame with a huge seq or utime would otherwise lock out the real
  // stream for good (everything after it out of order or regressed in time).
  std::int64_t max_seq_jump = 4000;       // 10 s of 400 Hz states
  std::int64_t max_utime_jump_us = 10000000;  // 10 s
  FrameRanges ranges;
};

// The checks, separate from transport so a conformance test can feed any frames.
class FrameValidator {
 public:
  explicit FrameValidator(const FrameCheckOptions& options) : options_(options) {}
  // Returns true and records the frame as the newest, or false with *reason set. now: runtime clock.
  bool check(const SensorFrame& f, Nanos now, RejectReason* reason);
  void countMalformed() { ++counters_.rejected[static_cast<int>(RejectReason::Malformed)]; }
  const HalCounters& counters() const { return counters_; }
  HalCounters& counters() { return counters_; }
  std::int64_t lastSeq() const { return last_seq_; }

 private:
  FrameCheckOptions options_;
  HalCounters counters_;
  bool have_last_ = false;
  std::int64_t last_seq_ = -1;
  std::int64_t last_utime_ = 0;
};

enum class ReadStatus { Fresh, Timeout, Stopped };

class Hal {
 public:
  virtual ~Hal() = default;
  // Waits up to `timeout` (0: poll) for a new valid frame; on Fresh *frame is the newest valid
  // frame that arrived (older valid ones in the same poll are superseded, counted as gaps).
  virtual ReadStatus read(SensorFrame* frame, Nanos timeout) = 0;
  virtual bool write(const CommandFrame& command) = 0;
  virtual const HalCounters& counters() const = 0;
};

}  // namespace stride::runtime
