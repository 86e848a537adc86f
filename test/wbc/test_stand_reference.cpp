// The stand-up and sway references: continuous, reaching the nominal pose, derivatives consistent.
#include <stride/wbc/stand_reference.hpp>

#include <gtest/gtest.h>

using namespace stride::wbc;

namespace {
const stride::robot::RobotDescription& desc() {
  static const auto d = stride::robot::RobotDescription::fromUrdfFile(stride::robot::RobotDescription::defaultUrdfPath());
  return d;
}
double yawOf(const Eigen::Quaterniond& q) {
  const Mat3 R = q.toRotationMatrix();
  return std::atan2(R(1, 0), R(0, 0));
}
}  // namespace

TEST(StandReference, StandsUpFromACrouchToTheNominalHeight) {
  StandMotion mo;
  mo.stand_up_duration_s = 1.0;
  StandReference sr(desc(), mo);
  WbcState s;
  s.base_pos = Vec3(1.0, 2.0, 0.30);
  s.base_quat = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Vec3::UnitZ()));
  const double r = desc().footRadius();
  FootArray feet{Vec3(1.3, 2.2, r), Vec3(1.3, 1.8, r), Vec3(0.7, 2.2, r), Vec3(0.7, 1.8, r)};
  sr.start(5.0, s, feet);
  WbcReference ref;
  sr.sample(5.0, &ref);
  EXPECT_LT((ref.base_pos - s.base_pos).norm(), 1e-12);
  sr.sample(6.5, &ref);
  EXPECT_NEAR(ref.base_pos.z(), desc().srbd().nominal_base_height, 1e-12);
  EXPECT_NEAR(ref.base_pos.x(), 1.0, 1e-12);
  EXPECT_NEAR(yawOf(ref.base_quat), 0.3, 1e-12);
  EXPECT_LT(ref.base_lin_vel.norm(), 1e-12);
  for (int l = 0; l < kNumLegs; ++l) {
    EXPECT_TRUE(ref.contact[l]);
    EXPECT_NEAR(ref.foot_force[l].z(), desc().totalMass() * 9.81 / 4, 1e-9);
  }
  // Velocity is the derivative of position (central differences) mid-way.
  WbcReference a, b;
  const double h = 1e-6;
  sr.sample(5.4 - h, &a);
  sr.sample(5.4 + h, &b);
  sr.sample(5.4, &ref);
  EXPECT_LT(((b.base_pos - a.base_pos) / (2 * h) - ref.base_lin_vel).norm(), 1e-6);
  EXPECT_LT(((b.base_lin_vel - a.base_lin_vel) / (2 * h) - ref.base_lin_acc).norm(), 1e-5);
}

TEST(StandReference, SwayHasTheScriptedAmplitudesAndConsistentRates) {
  StandMotion mo;
  mo.stand_up_duration_s = 1.0;
  mo.sway = BaseSway{0.05, 10.0 * M_PI / 180.0, 0.5, 1.5};
  StandReference sr(desc(), mo);
  WbcState s;
  s.base_pos = Vec3(0, 0, desc().srbd().nominal_base_height);
  const double r = desc().footRadius();
  FootArray feet{Vec3(0.3, 0.2, r), Vec3(0.3, -0.2, r), Vec3(-0.3, 0.2, r), Vec3(-0.3, -0.2, r)};
  sr.start(0.0, s, feet);
  double max_y = 0, max_yaw = 0;
  WbcReference ref;
  for (double t = 1.5; t < 5.5; t += 0.0025) {
    sr.sample(t, &ref);
    max_y = std::max(max_y, std::abs(ref.base_pos.y()));
    max_yaw = std::max(max_yaw, std::abs(yawOf(ref.base_quat)));
  }
  EXPECT_NEAR(max_y, 0.05, 1e-4);
  EXPECT_NEAR(max_yaw, 10.0 * M_PI / 180.0, 1e-4);
  WbcReference a, b;
  const double h = 1e-6, t = 2.3;
  sr.sample(t - h, &a);
  sr.sample(t + h, &b);
  sr.sample(t, &ref);
  EXPECT_LT(((b.base_pos - a.base_pos) / (2 * h) - ref.base_lin_vel).norm(), 1e-6);
  EXPECT_NEAR((yawOf(b.base_quat) - yawOf(a.base_quat)) / (2 * h), ref.base_ang_vel.z(), 1e-6);
  EXPECT_NEAR((b.base_ang_vel.z() - a.base_ang_vel.z()) / (2 * h), ref.base_ang_acc.z(), 1e-5);
}

TEST(StandReference, PitchAndYawRatesMatchTheOrientation) {
  StandMotion mo;
  mo.sway = BaseSway{0.0, 0.2, 0.7, 1.0, 0.15, 0.02, 0.0};
  StandReference sr(desc(), mo);
  WbcState s;
  s.base_pos = Vec3(0, 0, 0.5);
  FootArray feet{Vec3(0.3, 0.2, 0), Vec3(0.3, -0.2, 0), Vec3(-0.3, 0.2, 0), Vec3(-0.3, -0.2, 0)};
  sr.start(0.0, s, feet);
  const double h = 1e-6;
  for (double t : {1.3, 1.9, 2.6}) {
    WbcReference a, b, r;
    sr.sample(t - h, &a);
    sr.sample(t + h, &b);
    sr.sample(t, &r);
    // omega from the quaternion derivative: R(t+h) R(t-h)^T ~ exp(2 h omega^)
    const Eigen::AngleAxisd d(b.base_quat * a.base_quat.conjugate());
    EXPECT_LT((d.angle() * d.axis() / (2 * h) - r.base_ang_vel).norm(), 1e-6) << t;
    EXPECT_LT(((b.base_ang_vel - a.base_ang_vel) / (2 * h) - r.base_ang_acc).norm(), 1e-5) << t;
    EXPECT_LT(((b.base_pos - a.base_pos) / (2 * h) - r.base_lin_vel).norm(), 1e-6) << t;
  }
}
