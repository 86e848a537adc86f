#include "stride/wbc/actuation_delay.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace stride::wbc {

ActuationDelayEstimator::ActuationDelayEstimator(const JointVector& torque_limits, double time_constant_ticks)
    : limits_(torque_limits), alpha_(1.0 / std::max(1.0, time_constant_ticks)) {}

void ActuationDelayEstimator::recordCommand(const JointCommandRecord& command) {
  head_ = (head_ + 1) % static_cast<int>(ring_.size());
  ring_[static_cast<size_t>(head_)] = command;
  recorded_ = std::min(recorded_ + 1, static_cast<int>(ring_.size()));
}

void ActuationDelayEstimator::observe(const JointVector& tau, const JointVector& q, const JointVector& qd) {
  if (recorded_ < static_cast<int>(ring_.size()) || !tau.allFinite()) return;
  const int n = static_cast<int>(ring_.size());
  for (int lag = 1; lag <= kMaxLag; ++lag) {
    // lag 1: the newest command (sent in answer to the previous measurement).
    const JointCommandRecord& c = ring_[static_cast<size_t>((head_ - (lag - 1) + n) % n)];
    if (!c.valid) return;  // damping in the window: no evidence this tick
  }
  double best = 0.0;
  int best_lag = -1;
  for (int lag = 1; lag <= kMaxLag; ++lag) {
    const JointCommandRecord& c = ring_[static_cast<size_t>((head_ - (lag - 1) + n) % n)];
    double e = 0.0;
    for (int j = 0; j < kNumJoints; ++j) {
      const double predicted = c.tau_ff[j] + c.kp[j] * (c.q_des[j] - q[j]) + c.kd[j] * (c.qd_des[j] - qd[j]);
      if (std::abs(tau[j]) >= limits_[j] - 1e-6 || std::abs(predicted) >= limits_[j]) continue;  // clamped
      e += (tau[j] - predicted) * (tau[j] - predicted);
    }
    double& avg = error_[static_cast<size_t>(lag)];
    avg = samples_ == 0 ? e : avg + alpha_ * (e - avg);
    if (best_lag < 0 || avg < best) {
      best = avg;
      best_lag = lag;
    }
  }
  ++samples_;
  if (samples_ < static_cast<int>(1.0 / alpha_)) return;
  // A clear winner only: the runner-up's error at least twice the best one's.
  double second = std::numeric_limits<double>::infinity();
  for (int lag = 1; lag <= kMaxLag; ++lag)
    if (lag != best_lag) second = std::min(second, error_[static_cast<size_t>(lag)]);
  if (second >= 2.0 * best) best_lag_ = best_lag;
}

void DelayPredictor::record(const DofVector& qdd) {
  head_ = (head_ + 1) % kMaxTicks;
  ring_[static_cast<size_t>(head_)] = qdd;
  count_ = std::min(count_ + 1, kMaxTicks);
}

WbcState DelayPredictor::predict(const WbcState& m, int ticks, double dt) const {
  WbcState s = m;
  ticks = std::min({ticks, count_, kMaxTicks});
  for (int k = ticks - 1; k >= 0; --k) {  // oldest in-flight command first
    const DofVector& a = ring_[static_cast<size_t>((head_ - k + kMaxTicks) % kMaxTicks)];
    // Semi-implicit Euler, as the simulator integrates.
    s.base_lin_vel += dt * a.segment<3>(0);
    s.base_ang_vel += dt * a.segment<3>(3);
    s.qd += dt * a.segment<kNumJoints>(6);
    s.base_pos += dt * s.base_lin_vel;
    const Vec3 w = s.base_ang_vel * dt;  // base frame
    const double angle = w.norm();
    if (angle > 1e-12) s.base_quat = (s.base_quat * Eigen::Quaterniond(Eigen::AngleAxisd(angle, w / angle))).normalized();
    s.q += dt * s.qd;
  }
  s.time = m.time + ticks * dt;
  return s;
}

}  // namespace stride::wbc
