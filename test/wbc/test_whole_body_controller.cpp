// The task QP: its solution satisfies the equations of motion, the no-slip and force constraints,
// the torque limits; it tracks the base and swing tasks when they are feasible.
#include "wbc_test_util.hpp"

#include <stride/wbc/stand_reference.hpp>
#include <stride/wbc/whole_body_controller.hpp>

#include <gtest/gtest.h>

using namespace stride::wbc;
using namespace stride::wbc::test;

namespace {

std::unique_ptr<WholeBodyController> makeWbc(const WbcGains& gains = WbcGains{}) {
  return std::make_unique<WholeBodyController>(
      description(), ControllerModel::fromUrdfFile(stride::robot::RobotDescription::defaultUrdfPath()), gains, 0.0025);
}

// A reference that holds the given state with the feet where they are.
WbcReference holdReference(const WbcState& s, const ControllerModel& m) {
  WbcReference r;
  r.base_pos = s.base_pos;
  r.base_quat = s.base_quat;
  for (int leg = 0; leg < kNumLegs; ++leg) {
    r.foot_pos[leg] = m.footPosition(leg);
    r.contact[leg] = true;
    r.foot_force[leg] = Vec3(0, 0, m.totalMass() * 9.81 / 4);
  }
  return r;
}

// Checks the physics of the QP's answer: EOM with the recovered torques, stance no-slip,
// zero force off stance, the pyramid and the torque limits.
void expectPhysicallyConsistent(const WholeBodyController& wbc, const WbcOutput& out, double mu, double tau_max) {
  const ControllerModel& m = wbc.model();
  DofVector gen_force = DofVector::Zero();
  gen_force.tail<kNumJoints>() = out.tau;
  for (int leg = 0; leg < kNumLegs; ++leg) gen_force += m.footJacobian(leg).transpose() * out.force[leg];
  const DofVector residual = m.massMatrix() * out.qdd + m.bias() - gen_force;
  EXPECT_LT(residual.norm(), 1e-3) << residual.transpose();
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const Vec3& f = out.force[leg];
    if (out.stance[leg]) {
      EXPECT_LT((m.footJacobian(leg) * out.qdd + m.footJdotQd(leg)).norm(), 1e-4) << "leg " << leg;
      EXPECT_GE(f.z(), wbc.gains().min_normal_force - 1e-4);
      EXPECT_LE(std::abs(f.x()) + std::abs(f.y()), mu * f.z() + 1e-4);  // the friction diamond
    } else {
      EXPECT_LT(f.norm(), 1e-5) << "leg " << leg;
    }
  }
  EXPECT_LE(out.tau.cwiseAbs().maxCoeff(), tau_max + 1e-6);
}

}  // namespace

TEST(WholeBodyController, StandingStillCarriesTheWeight) {
  auto wbc = makeWbc();
  WbcState s = nominalState();
  const_cast<ControllerModel&>(wbc->model()).update(s);
  const WbcReference r = holdReference(s, wbc->model());
  const WbcOutput& out = wbc->tick(s, r);
  ASSERT_TRUE(out.solved);
  expectPhysicallyConsistent(*wbc, out, wbc->gains().friction_coeff, 80.0);
  double fz = 0;
  for (int leg = 0; leg < kNumLegs; ++leg) fz += out.force[leg].z();
  EXPECT_NEAR(fz, wbc->model().totalMass() * 9.81, 0.5);
  EXPECT_LT(out.qdd.head<6>().norm(), 1e-2);
}

TEST(WholeBodyController, BaseErrorGivesPdAcceleration) {
  auto wbc = makeWbc();
  WbcState s = nominalState();
  const_cast<ControllerModel&>(wbc->model()).update(s);
  WbcReference r = holdReference(s, wbc->model());
  r.base_pos += Vec3(0.0, 0.01, 0.005);
  const WbcOutput& out = wbc->tick(s, r);
  ASSERT_TRUE(out.solved);
  expectPhysicallyConsistent(*wbc, out, wbc->gains().friction_coeff, 80.0);
  const Vec3 expected = wbc->gains().base_pos_kp * Vec3(0.0, 0.01, 0.005);
  EXPECT_LT((out.qdd.head<3>() - expected).norm(), 0.05 * expected.norm()) << out.qdd.head<3>().transpose();
}

TEST(WholeBodyController, SwingFootTracksAndCarriesNoForce) {
  auto wbc = makeWbc();
  WbcState s = nominalState();
  s.foot_contact[0] = false;
  const_cast<ControllerModel&>(wbc->model()).update(s);
  WbcReference r = holdReference(s, wbc->model());
  r.contact[0] = false;
  r.foot_force[0].setZero();
  r.foot_pos[0] += Vec3(0, 0, 0.01);
  for (int leg = 1; leg < kNumLegs; ++leg) r.foot_force[leg] = Vec3(0, 0, wbc->model().totalMass() * 9.81 / 3);
  const WbcOutput& out = wbc->tick(s, r);
  ASSERT_TRUE(out.solved);
  EXPECT_FALSE(out.stance[0]);
  expectPhysicallyConsistent(*wbc, out, wbc->gains().friction_coeff, 80.0);
  const Vec3 foot_acc = wbc->model().footJacobian(0) * out.qdd + wbc->model().footJdotQd(0);
  EXPECT_GT(foot_acc.z(), 0.5 * wbc->gains().swing_kp * 0.01) << foot_acc.transpose();
}

TEST(WholeBodyController, TorqueLimitsHoldWhenTheTaskAsksForMore) {
  WbcGains g;
  g.torque_limit = 40.0;
  auto wbc = makeWbc(g);
  WbcState s = nominalState();
  const_cast<ControllerModel&>(wbc->model()).update(s);
  WbcReference r = holdReference(s, wbc->model());
  r.base_lin_acc = Vec3(0, 0, 15.0);  // far more than 40 N m per joint can give
  const WbcOutput& out = wbc->tick(s, r);
  ASSERT_TRUE(out.solved);
  expectPhysicallyConsistent(*wbc, out, g.friction_coeff, 40.0);
  EXPECT_GT(out.tau.cwiseAbs().maxCoeff(), 39.0);  // the limit is active
}

TEST(WholeBodyController, RandomStatesStayConsistentAcrossContactChanges) {
  for (bool reinit : {false, true}) {
    WbcGains g;
    g.reinit_on_contact_change = reinit;
    auto wbc = makeWbc(g);
    std::mt19937 rng(21);
    int solved = 0;
    for (int k = 0; k < 40; ++k) {
      WbcState s = nominalState();
      std::uniform_real_distribution<double> un(-1, 1);
      for (int j = 0; j < kNumJoints; ++j) s.qd[j] = 0.5 * un(rng);
      s.base_lin_vel = Vec3(0.1 * un(rng), 0.1 * un(rng), 0.05 * un(rng));
      const_cast<ControllerModel&>(wbc->model()).update(s);
      WbcReference r = holdReference(s, wbc->model());
      const int swing = (k / 5) % 5;  // 4 = all stance
      for (int leg = 0; leg < kNumLegs; ++leg) {
        r.contact[leg] = leg != swing;
        s.foot_contact[leg] = leg != swing;
      }
      const WbcOutput& out = wbc->tick(s, r);
      if (out.solved) {
        ++solved;
        expectPhysicallyConsistent(*wbc, out, g.friction_coeff, 80.0);
      }
    }
    EXPECT_EQ(solved, 40) << "reinit " << reinit;
    EXPECT_EQ(wbc->failedSolves(), 0);
    if (reinit) EXPECT_GT(wbc->qp().setups(), 1);
    else EXPECT_EQ(wbc->qp().setups(), 1);
  }
}

// A hip pushed past its URDF range or a knee flailing (a kick, a fall) keeps its joint targets
// inside the range and the speed bound: the robot side rejects targets beyond them (stride_sim:
// 0.1 rad outside the range, 100 rad/s), which in a lockstep run stalled the loop for the sim's
// 10 s timeout per command and damped the robot.
TEST(WholeBodyController, JointTargetsStayInsideTheJointRange) {
  auto wbc = makeWbc();
  WbcState s = nominalState();
  const_cast<ControllerModel&>(wbc->model()).update(s);
  const WbcReference r = holdReference(s, wbc->model());
  const WbcOutput& nominal = wbc->tick(s, r);
  EXPECT_FALSE(nominal.joint_target_clamped);
  EXPECT_EQ(wbc->jointTargetClamps(), 0);

  const auto lower = description().lowerLimits(), upper = description().upperLimits();
  s.q[0] = upper[0] + 0.15;  // LF HAA abducted 0.15 rad past its limit, still moving out
  s.qd[0] = 2.0;
  s.q[3] = lower[3] - 0.12;  // LH HAA past its lower limit
  s.qd[5] = -3.0 * wbc->gains().max_joint_speed_target;  // LH KFE flailing
  const WbcOutput& out = wbc->tick(s, r);
  EXPECT_TRUE(out.joint_target_clamped);
  EXPECT_EQ(wbc->jointTargetClamps(), 1);
  for (int j = 0; j < kNumJoints; ++j) {
    EXPECT_GE(out.q_des[j], lower[j]) << "joint " << j;
    EXPECT_LE(out.q_des[j], upper[j]) << "joint " << j;
  }
  EXPECT_DOUBLE_EQ(out.q_des[0], upper[0]);
  EXPECT_DOUBLE_EQ(out.q_des[3], lower[3]);
  EXPECT_DOUBLE_EQ(out.qd_des[5], -wbc->gains().max_joint_speed_target);
  EXPECT_LE(out.qd_des.cwiseAbs().maxCoeff(), wbc->gains().max_joint_speed_target);
  // Joints inside their range keep the one-tick prediction.
  EXPECT_NEAR(out.q_des[1], s.q[1] + 0.0025 * s.qd[1], 1e-3);
}

// A base acceleration asked along the diagonal needs more friction than the ground gives: the
// tangential forces stay inside the diamond |f_x| + |f_y| <= mu f_z (MuJoCo's pyramid has that
// section). The box |f_x|, |f_y| <= mu f_z it replaced gave up to 2 mu f_z here.
TEST(WholeBodyController, DiagonalPushStaysInsideTheFrictionDiamond) {
  auto wbc = makeWbc();
  WbcState s = nominalState();
  const_cast<ControllerModel&>(wbc->model()).update(s);
  WbcReference r = holdReference(s, wbc->model());
  r.base_lin_acc = Vec3(8.0, 8.0, 0.0);
  const WbcOutput& out = wbc->tick(s, r);
  ASSERT_TRUE(out.solved);
  expectPhysicallyConsistent(*wbc, out, wbc->gains().friction_coeff, 80.0);
  double ratio = 0.0;
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const Vec3& f = out.force[leg];
    ratio = std::max(ratio, (std::abs(f.x()) + std::abs(f.y())) / f.z());
  }
  EXPECT_NEAR(ratio, wbc->gains().friction_coeff, 0.02) << "the friction limit is active";
}
