// Actuation delay: the estimator finds the lag of the command that explains the applied torques,
// says nothing without evidence, and the predictor integrates the in-flight accelerations.
#include <stride/wbc/actuation_delay.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <deque>
#include <random>

using namespace stride::wbc;

namespace {

// Commands varying like a trot's torques (a few Hz), a PD part, and the robot side applying the
// command `lag` ticks old on its own joint state, saturated at the limit.
int estimateLag(int lag, double noise, int ticks, bool constant_commands = false) {
  const JointVector limits = JointVector::Constant(80.0);
  ActuationDelayEstimator est(limits);
  std::mt19937 rng(7);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::deque<JointCommandRecord> sent;
  for (int k = 0; k < ticks; ++k) {
    const double t = 0.0025 * k;
    JointVector q, qd;
    for (int j = 0; j < kNumJoints; ++j) {
      q[j] = 0.3 * std::sin(2.0 * M_PI * 1.5 * t + j);
      qd[j] = 0.3 * 2.0 * M_PI * 1.5 * std::cos(2.0 * M_PI * 1.5 * t + j);
    }
    if (static_cast<int>(sent.size()) >= lag) {
      const JointCommandRecord& c = sent[sent.size() - static_cast<size_t>(lag)];
      JointVector tau;
      for (int j = 0; j < kNumJoints; ++j) {
        const double v = c.tau_ff[j] + c.kp[j] * (c.q_des[j] - q[j]) + c.kd[j] * (c.qd_des[j] - qd[j]) + noise * n01(rng);
        tau[j] = std::clamp(v, -limits[j], limits[j]);
      }
      est.observe(tau, q, qd);
    }
    JointCommandRecord c;
    for (int j = 0; j < kNumJoints; ++j) {
      c.tau_ff[j] = constant_commands ? 10.0 : 40.0 * std::sin(2.0 * M_PI * 2.5 * t + 0.7 * j) + 50.0 * (j % 3 == 2);
      c.q_des[j] = q[j];
      c.qd_des[j] = qd[j];
      c.kp[j] = 5.0;
      c.kd[j] = 1.0;
    }
    c.valid = true;
    est.recordCommand(c);
    sent.push_back(c);
    if (sent.size() > 64) sent.pop_front();
  }
  return est.bestLag();
}

}  // namespace

TEST(ActuationDelayEstimator, FindsTheLagOfTheAppliedCommand) {
  for (int lag : {1, 2, 5, 9, 17}) EXPECT_EQ(estimateLag(lag, 0.5, 1200), lag) << "true lag " << lag;
}

TEST(ActuationDelayEstimator, NoEstimateWithoutEvidence) {
  EXPECT_EQ(estimateLag(9, 0.5, 150), -1) << "before the warm-up";
  EXPECT_EQ(estimateLag(9, 0.5, 1200, /*constant_commands=*/true), -1) << "every lag explains constant torques";
}

TEST(ActuationDelayEstimator, NonFiniteTorquesAreIgnored) {
  ActuationDelayEstimator est(JointVector::Constant(80.0));
  JointCommandRecord c;
  c.valid = true;
  for (int k = 0; k < 400; ++k) {
    est.recordCommand(c);
    est.observe(JointVector::Constant(std::nan("")), JointVector::Zero(), JointVector::Zero());
  }
  EXPECT_EQ(est.samples(), 0);
  EXPECT_EQ(est.bestLag(), -1);
}

TEST(DelayPredictor, IntegratesTheInFlightAccelerationsOldestFirst) {
  DelayPredictor p;
  const double dt = 0.0025;
  DofVector a = DofVector::Zero();
  a[0] = 1.0;   // base x acceleration, world
  a[5] = 2.0;   // base yaw acceleration, base frame
  a[6] = -3.0;  // first joint
  for (int k = 0; k < 8; ++k) p.record(DofVector::Zero());  // old commands: already acted
  for (int k = 0; k < 8; ++k) p.record(a);
  WbcState m;
  m.time = 1.0;
  m.base_lin_vel = Vec3(0.5, 0.0, 0.0);
  const WbcState s = p.predict(m, 8, dt);
  // Semi-implicit Euler over 8 steps: x = v0 T + a dt^2 (1 + ... + 8).
  const double T = 8 * dt;
  EXPECT_NEAR(s.base_pos.x(), 0.5 * T + 1.0 * dt * dt * 36.0, 1e-12);
  EXPECT_NEAR(s.base_lin_vel.x(), 0.5 + 1.0 * T, 1e-12);
  EXPECT_NEAR(s.base_ang_vel.z(), 2.0 * T, 1e-12);
  EXPECT_NEAR(Eigen::AngleAxisd(s.base_quat).angle(), 2.0 * dt * dt * 36.0, 1e-9);
  EXPECT_NEAR(s.qd[0], -3.0 * T, 1e-12);
  EXPECT_NEAR(s.time, 1.0 + T, 1e-12);
  const WbcState same = p.predict(m, 0, dt);
  EXPECT_EQ(same.base_pos, m.base_pos);
  EXPECT_EQ(same.time, m.time);
}
