#pragma once
// Actuation delay: commands that act some ticks after the state they answer (a slow bus, a busy
// driver; issue #8's command-delay fault). Two parts, both allocation-free per tick:
//   ActuationDelayEstimator  finds the delay from the robot side's reported applied torques: the
//                            applied torque of tick n is tau_ff + kp (q_des - q) + kd (qd_des - qd)
//                            of the command that acted, so the lag whose command explains the
//                            applied torques best (running mean squared error) is the delay.
//   DelayPredictor           a Smith predictor on the controller's own accelerations: the state a
//                            command will act on is the measured state advanced through the
//                            accelerations of the commands still in flight.
#include <stride/wbc/types.hpp>

#include <array>

namespace stride::wbc {

struct JointCommandRecord {
  JointVector tau_ff = JointVector::Zero(), q_des = JointVector::Zero(), qd_des = JointVector::Zero();
  JointVector kp = JointVector::Zero(), kd = JointVector::Zero();
  bool valid = false;  // false: damping or nothing sent
};

class ActuationDelayEstimator {
 public:
  static constexpr int kMaxLag = 24;  // ticks (60 ms at 400 Hz)
  // time_constant_ticks: the running error's memory; torque_limit: saturated joints are skipped.
  explicit ActuationDelayEstimator(const JointVector& torque_limits, double time_constant_ticks = 200.0);

  // Per tick, in order: the new measurement (applied torques and the joint state they were
  // computed on), then the command sent in answer to it.
  void observe(const JointVector& tau_applied, const JointVector& q, const JointVector& qd);
  void recordCommand(const JointCommandRecord& command);

  // The lag (ticks between a command's record and the measurement that shows it applied) with the
  // smallest running error; -1 until enough evidence (warm-up, or no lag clearly best).
  int bestLag() const { return best_lag_; }
  double error(int lag) const { return error_[static_cast<size_t>(lag)]; }
  int samples() const { return samples_; }

 private:
  JointVector limits_;
  double alpha_;
  std::array<JointCommandRecord, kMaxLag + 1> ring_{};  // ring_[head_] is the newest command
  int head_ = 0, recorded_ = 0, samples_ = 0, best_lag_ = -1;
  std::array<double, kMaxLag + 1> error_{};
};

class DelayPredictor {
 public:
  static constexpr int kMaxTicks = 32;
  // The accelerations (the QP's qdd) of the command just sent.
  void record(const DofVector& qdd);
  // The measured state advanced by `ticks` ticks of dt through the newest `ticks` recorded
  // accelerations (oldest first); ticks <= 0 returns it unchanged. Contacts are the measured ones.
  WbcState predict(const WbcState& measured, int ticks, double dt) const;

 private:
  std::array<DofVector, kMaxTicks> ring_{};
  int head_ = 0, count_ = 0;
};

}  // namespace stride::wbc
