// The controller's rigid-body terms: Jacobians and Jdot*qd against finite differences, the mass
// matrix and bias forces against MuJoCo's own forward dynamics, the joint and foot mapping.
#include "wbc_test_util.hpp"

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

using namespace stride::wbc;
using namespace stride::wbc::test;

namespace {
std::unique_ptr<ControllerModel> makeModel() {
  return ControllerModel::fromUrdfFile(stride::robot::RobotDescription::defaultUrdfPath());
}
}  // namespace

TEST(ControllerModel, LoadsFloatingBaseWithUrdfMass) {
  auto m = makeModel();
  EXPECT_NEAR(m->totalMass(), description().totalMass(), 1e-3);
  EXPECT_NEAR(m->gravity(), 9.81, 1e-9);
  EXPECT_EQ(m->mujocoModel()->nv, 18);
}

TEST(ControllerModel, MissingFileIsAClearError) {
  try {
    ControllerModel::fromUrdfFile("/nonexistent/robot.urdf");
    FAIL() << "no error";
  } catch (const ControllerModelError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/robot.urdf"), std::string::npos) << e.what();
  }
}

TEST(ControllerModel, FeetMatchTheDescriptionsKinematics) {
  auto m = makeModel();
  std::mt19937 rng(3);
  for (int trial = 0; trial < 5; ++trial) {
    WbcState s = randomState(rng);
    m->update(s);
    const Mat3 R = s.base_quat.toRotationMatrix();
    for (int leg = 0; leg < kNumLegs; ++leg) {
      const Vec3 expected = s.base_pos + R * description().footPositionBase(leg, s.q.segment<3>(3 * leg));
      EXPECT_LT((m->footPosition(leg) - expected).norm(), 1e-5) << "leg " << leg;
    }
  }
}

TEST(ControllerModel, FootJacobianMatchesFiniteDifferences) {
  auto m = makeModel();
  std::mt19937 rng(7);
  const double h = 1e-6;
  for (int trial = 0; trial < 5; ++trial) {
    WbcState s = randomState(rng);
    m->update(s);
    FootArray p0, v_model;
    std::array<FootJacobian, kNumLegs> J;
    for (int leg = 0; leg < kNumLegs; ++leg) {
      p0[leg] = m->footPosition(leg);
      J[leg] = m->footJacobian(leg);
      v_model[leg] = m->footVelocity(leg);
    }
    // Column by column: perturb one generalized velocity component and integrate for h.
    for (int k = 0; k < kNumDofs; ++k) {
      WbcState unit = s;
      unit.base_lin_vel.setZero();
      unit.base_ang_vel.setZero();
      unit.qd.setZero();
      if (k < 3) unit.base_lin_vel[k] = 1.0;
      else if (k < 6) unit.base_ang_vel[k - 3] = 1.0;
      else unit.qd[k - 6] = 1.0;
      WbcState plus = advance(unit, h), minus = advance(unit, -h);
      m->update(plus);
      FootArray pp;
      for (int leg = 0; leg < kNumLegs; ++leg) pp[leg] = m->footPosition(leg);
      m->update(minus);
      for (int leg = 0; leg < kNumLegs; ++leg) {
        const Vec3 fd = (pp[leg] - m->footPosition(leg)) / (2 * h);
        EXPECT_LT((fd - J[leg].col(k)).norm(), 1e-6) << "leg " << leg << " dof " << k;
      }
    }
    for (int leg = 0; leg < kNumLegs; ++leg) {
      EXPECT_LT((v_model[leg] - J[leg] * velocityVector(s)).norm(), 1e-12);
    }
  }
}

TEST(ControllerModel, JdotQdMatchesFiniteDifferences) {
  auto m = makeModel();
  std::mt19937 rng(11);
  const double h = 1e-6;
  for (int trial = 0; trial < 5; ++trial) {
    WbcState s = randomState(rng);
    const DofVector v = velocityVector(s);
    m->update(s);
    FootArray jdqd;
    for (int leg = 0; leg < kNumLegs; ++leg) jdqd[leg] = m->footJdotQd(leg);
    // d/dt (J(q) v) along q' = v with v held constant is Jdot v.
    m->update(advance(s, h));
    FootArray jp;
    for (int leg = 0; leg < kNumLegs; ++leg) jp[leg] = m->footJacobian(leg) * v;
    m->update(advance(s, -h));
    for (int leg = 0; leg < kNumLegs; ++leg) {
      const Vec3 fd = (jp[leg] - m->footJacobian(leg) * v) / (2 * h);
      EXPECT_LT((fd - jdqd[leg]).norm(), 1e-4 * (1.0 + fd.norm())) << "leg " << leg << " fd " << fd.transpose()
                                                                    << " model " << jdqd[leg].transpose();
    }
  }
}

TEST(ControllerModel, MassMatrixAndBiasReproduceForwardDynamics) {
  auto cm = makeModel();
  const mjModel* m = cm->mujocoModel();
  mjData* d = mj_makeData(m);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 5; ++trial) {
    WbcState s = randomState(rng);
    cm->update(s);
    // The same state in MuJoCo's own data, a random generalized force, forward dynamics.
    mju_copy(d->qpos, cm->mujocoData()->qpos, m->nq);
    mju_copy(d->qvel, cm->mujocoData()->qvel, m->nv);
    DofVector f_stride;
    for (int k = 0; k < kNumDofs; ++k) f_stride[k] = 20.0 * u(rng);
    mju_zero(d->qfrc_applied, m->nv);
    for (int k = 0; k < 6; ++k) d->qfrc_applied[k] = f_stride[k];
    for (int j = 0; j < kNumJoints; ++j) d->qfrc_applied[cm->mujocoDofOfStrideJoint(j)] = f_stride[6 + j];
    mj_forward(m, d);
    DofVector qacc;
    for (int k = 0; k < 6; ++k) qacc[k] = d->qacc[k];
    for (int j = 0; j < kNumJoints; ++j) qacc[6 + j] = d->qacc[cm->mujocoDofOfStrideJoint(j)];
    const DofVector residual = cm->massMatrix() * qacc + cm->bias() - f_stride;
    EXPECT_LT(residual.norm(), 1e-8 * (1.0 + f_stride.norm())) << residual.transpose();
    EXPECT_LT((cm->massMatrix() - cm->massMatrix().transpose()).norm(), 1e-12);
  }
  mj_deleteData(d);
}
