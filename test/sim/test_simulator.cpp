// The physics side of stride_sim without LCM: initial poses on the terrain, sensors at rest,
// command validation, torque limits, damping and the fall check, pushes, noise determinism.
#include "simulator.hpp"

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <cmath>
#include <string>

using stride::robot::kNumJoints;
using stride::robot::RobotDescription;
using stride::scenario::parseScenario;
using stride::sim::CommandVerdict;
using stride::sim::InitialPose;
using stride::sim::SimOptions;
using stride::sim::Simulator;
using stride_lcm::joint_command_t;

namespace {

const RobotDescription& description() {
  static const RobotDescription d = RobotDescription::fromUrdfFile(RobotDescription::defaultUrdfPath());
  return d;
}

joint_command_t holdNominal(std::int64_t seq, std::int64_t state_seq) {
  joint_command_t c{};
  c.seq = seq;
  c.state_seq = state_seq;
  c.mode = joint_command_t::MODE_TORQUE_PD;
  for (int i = 0; i < kNumJoints; ++i) {
    c.q_des[i] = description().nominalJoints()[i];
    c.kp[i] = 300;
    c.kd[i] = 8;
  }
  return c;
}

// Runs n ticks answering every state with the nominal PD hold.
void standFor(Simulator* sim, int n, std::int64_t* cmd_seq) {
  for (int k = 0; k < n; ++k) {
    ASSERT_EQ(sim->accept(holdNominal(++*cmd_seq, sim->seq()), sim->seq(), sim->seq()), CommandVerdict::Accepted);
    sim->tick();
  }
}

double minFootClearance(const Simulator& sim) {
  double lowest = 1e9;
  for (int leg = 0; leg < 4; ++leg) {
    const int g = sim.model().index().foot_geom[static_cast<size_t>(leg)];
    const double* p = sim.data()->geom_xpos + 3 * g;
    lowest = std::min(lowest, p[2] - description().footRadius() -
                                  stride::scenario::terrainHeight(sim.scenario(), p[0], p[1]));
  }
  return lowest;
}

const char* kFlat = "name: t\nduration_s: 10\ngait: stand\n";

}  // namespace

TEST(Simulator, InitialPosesRestOnTheTerrainAtTheStart) {
  const auto on_box = parseScenario(std::string(kFlat) +
                                    "start: {x: 2.0, y: 0.5, yaw_deg: 30}\n"
                                    "terrain: [{type: box, center: [2.0, 0.0, 0.1], size: [2.0, 4.0, 0.2]}]\n");
  for (InitialPose pose : {InitialPose::Stand, InitialPose::Crouch}) {
    SimOptions o;
    o.initial = pose;
    const Simulator sim(description(), on_box, o);
    EXPECT_NEAR(minFootClearance(sim), 1e-4, 1e-9);
    const auto& s = sim.state();
    EXPECT_NEAR(s.base_pos[0], 2.0, 1e-12);
    EXPECT_NEAR(s.base_pos[1], 0.5, 1e-12);
    double r, p, y;
    stride::sim::rollPitchYaw(s.base_quat, &r, &p, &y);
    EXPECT_NEAR(y, M_PI / 6, 1e-12);
    const double expected_h = pose == InitialPose::Stand ? description().srbd().nominal_base_height : 0.30;
    EXPECT_NEAR(s.base_pos[2], 0.2 + expected_h + 1e-4, 2e-3);
    EXPECT_EQ(s.seq, 0);
    EXPECT_FALSE(sim.fall().fell);
  }
}

TEST(Simulator, StandingSensorsContactsAndTiming) {
  const auto sc = parseScenario(kFlat);
  Simulator sim(description(), sc, SimOptions{});
  std::int64_t cmd_seq = 0;
  standFor(&sim, 800, &cmd_seq);  // 2 s
  const auto& s = sim.state();
  EXPECT_EQ(s.seq, 800);
  EXPECT_EQ(s.utime, 2000000);
  EXPECT_DOUBLE_EQ(sim.simTime(), 2.0);
  EXPECT_DOUBLE_EQ(sim.data()->time, 2.0);
  // At rest: the accelerometer reads +g up in the base frame, the gyro nothing, the IMU
  // orientation is the base's.
  EXPECT_NEAR(s.imu_acc[2], 9.81, 0.05);
  EXPECT_NEAR(std::hypot(s.imu_acc[0], s.imu_acc[1]), 0.0, 0.05);
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(s.imu_gyro[a], 0.0, 1e-3);
  for (int a = 0; a < 4; ++a) EXPECT_NEAR(s.imu_quat[a], s.base_quat[a], 1e-9);
  double total = 0;
  for (int leg = 0; leg < 4; ++leg) {
    EXPECT_TRUE(s.foot_contact[leg]) << leg;
    EXPECT_GT(s.foot_contact_force[leg], 60.0) << leg;
    total += s.foot_contact_force[leg];
  }
  EXPECT_NEAR(total, description().totalMass() * 9.81, 5.0);
  // Joint torques of the held command: PD about the nominal pose, inside the limits.
  for (int i = 0; i < kNumJoints; ++i) EXPECT_LT(std::abs(s.joint_tau[i]), 80.0);
  EXPECT_FALSE(sim.fall().fell);
  EXPECT_NEAR(s.base_pos[2], description().srbd().nominal_base_height, 0.03);
}

TEST(Simulator, ValidationReasons) {
  const auto sc = parseScenario(kFlat);
  Simulator sim(description(), sc, SimOptions{});
  auto c = holdNominal(5, 0);
  c.state_seq = 1;
  EXPECT_EQ(sim.validate(c, 0, 0), CommandVerdict::WrongStateSeq);
  c = holdNominal(5, 0);
  c.mode = 2;
  EXPECT_EQ(sim.validate(c, 0, 0), CommandVerdict::BadMode);
  c = holdNominal(5, 0);
  c.tau_ff[11] = INFINITY;
  EXPECT_EQ(sim.validate(c, 0, 0), CommandVerdict::NonFinite);
  c = holdNominal(5, 0);
  c.kp[2] = -1;
  EXPECT_EQ(sim.validate(c, 0, 0), CommandVerdict::BadGain);
  EXPECT_EQ(sim.accept(holdNominal(5, 0), 0, 0), CommandVerdict::Accepted);
  EXPECT_EQ(sim.validate(holdNominal(5, 0), 0, 0), CommandVerdict::OutOfOrder);
  EXPECT_EQ(sim.validate(holdNominal(4, 0), 0, 0), CommandVerdict::OutOfOrder);
  EXPECT_EQ(sim.validate(holdNominal(6, 0), 0, 0), CommandVerdict::Accepted);
  // Limits: feed-forward above the torque limit, gains above the caps, a PD target outside the
  // joint range (HAA of LF: [-0.72, 0.49] rad, 0.1 rad margin), a huge target velocity.
  c = holdNominal(6, 0);
  c.tau_ff[7] = -80.5;
  EXPECT_EQ(sim.validate(c, 0, 0), CommandVerdict::OutOfLimits);
  c = holdNominal(6, 0);
  c.kp[1] = 1500;
  EXPECT_EQ(sim.validate(c, 0, 0), CommandVerdict::OutOfLimits);
  c = holdNominal(6, 0);
  c.kd[4] = 150;
  EXPECT_EQ(sim.validate(c, 0, 0), CommandVerdict::OutOfLimits);
  c = holdNominal(6, 0);
  c.q_des[0] = 0.65;
  EXPECT_EQ(sim.validate(c, 0, 0), CommandVerdict::OutOfLimits);
  c.kp[0] = 0;  // without position gain the target is not used
  EXPECT_EQ(sim.validate(c, 0, 0), CommandVerdict::Accepted);
  c = holdNominal(6, 0);
  c.qd_des[5] = 1e3;
  EXPECT_EQ(sim.validate(c, 0, 0), CommandVerdict::OutOfLimits);
  c = holdNominal(6, 0);
  c.tau_ff[7] = -80.0;  // at the limit is fine
  EXPECT_EQ(sim.validate(c, 0, 0), CommandVerdict::Accepted);
  // A seq far above the last accepted one (a forged or corrupted message) would lock out the
  // real stream: rejected.
  EXPECT_EQ(sim.validate(holdNominal(5 + 24000, 0), 0, 0), CommandVerdict::Accepted);
  EXPECT_EQ(sim.validate(holdNominal(5 + 24001, 0), 0, 0), CommandVerdict::SeqJump);
  // The debug switch of stride_hal_check's negative tests lets bad values through.
  SimOptions broken;
  broken.debug_skip_value_checks = true;
  Simulator lax(description(), sc, broken);
  c = holdNominal(6, 0);
  c.q_des[2] = NAN;
  EXPECT_EQ(lax.validate(c, 0, 0), CommandVerdict::Accepted);
  EXPECT_EQ(sim.validate(c, 0, 0), CommandVerdict::NonFinite);
}

TEST(Simulator, TorquesAreClampedAndDampingModeIgnoresTargets) {
  const auto sc = parseScenario(kFlat);
  Simulator sim(description(), sc, SimOptions{});
  // Each term within its limit, the sum beyond: tau = 70 + 100 * 0.5 = 120 N m -> clamped to 80.
  auto c = holdNominal(1, 0);
  for (int i = 0; i < kNumJoints; ++i) {
    const double sign = i % 2 ? -1 : 1;
    c.kp[i] = 100;
    c.kd[i] = 0;
    c.tau_ff[i] = sign * 70.0;
    c.q_des[i] = description().nominalJoints()[i] + sign * 0.5;
  }
  ASSERT_EQ(sim.accept(c, 0, 0), CommandVerdict::Accepted);
  sim.tick();
  for (int i = 0; i < kNumJoints; ++i) EXPECT_DOUBLE_EQ(sim.state().joint_tau[i], (i % 2 ? -1 : 1) * 80.0);
  auto d = holdNominal(2, 1);
  d.mode = joint_command_t::MODE_DAMPING;
  ASSERT_EQ(sim.accept(d, 1, 1), CommandVerdict::Accepted);
  EXPECT_TRUE(sim.dampingHeld());
  sim.tick();
  // Damping: tau = -kd qd of the last substep (qd measured before that substep's integration).
  for (int i = 0; i < kNumJoints; ++i) EXPECT_LE(std::abs(sim.state().joint_tau[i]), 80.0);
  EXPECT_GT(std::abs(sim.state().joint_tau[1]), 0.0);
}

TEST(Simulator, WithoutCommandsTheRobotCollapsesAndTheFallIsDetected) {
  const auto sc = parseScenario(kFlat);
  Simulator sim(description(), sc, SimOptions{});
  for (int k = 0; k < 1200 && !sim.fall().fell; ++k) {
    sim.holdDamping();
    sim.tick();
  }
  ASSERT_TRUE(sim.fall().fell);
  EXPECT_GT(sim.fall().time_s, 0.05);
  EXPECT_TRUE(sim.fall().reason == "base_low" || sim.fall().reason.rfind("body_contact:", 0) == 0)
      << sim.fall().reason;
  if (sim.fall().reason.rfind("body_contact:", 0) == 0) {
    // Where and what the body touched: the flat scene's ground, at its surface.
    EXPECT_FALSE(sim.fall().contact_with.empty());
    EXPECT_NEAR(sim.fall().contact_pos[2], 0.0, 0.02);
  } else {
    EXPECT_TRUE(sim.fall().contact_with.empty());
  }
}

TEST(Simulator, TiltIsAFall) {
  const auto sc = parseScenario(kFlat);
  Simulator sim(description(), sc, SimOptions{});
  auto* d = const_cast<mjData*>(sim.data());
  // Roll the standing robot by 70 deg in place and lift it: the next tick reports a tilt.
  const Eigen::Quaterniond q(Eigen::AngleAxisd(70 * M_PI / 180, Eigen::Vector3d::UnitX()));
  sim.model().setBase(d, Eigen::Vector3d(0, 0, 1.5), q);
  sim.holdDamping();
  sim.tick();
  ASSERT_TRUE(sim.fall().fell);
  EXPECT_EQ(sim.fall().reason, "tilt");
}

TEST(Simulator, PushesMoveTheBaseAtTheirTime) {
  // Yawed by 90 deg so that the base and world frames differ for the twist checks below.
  const auto sc = parseScenario(std::string(kFlat) + "start: {x: 0, y: 0, yaw_deg: 90}\n"
                                "pushes: [{at_s: 0.5, force_n: [0, 150, 0], duration_s: 0.2}]\n");
  Simulator sim(description(), sc, SimOptions{});
  std::int64_t cmd_seq = 0;
  standFor(&sim, 200, &cmd_seq);  // to 0.5 s
  EXPECT_EQ(sim.pushesApplied(), 0);
  const double y0 = sim.state().base_pos[1];
  standFor(&sim, 80, &cmd_seq);  // to 0.7 s
  EXPECT_EQ(sim.pushesApplied(), 1);
  EXPECT_GT(sim.state().base_lin_vel[1], 0.02);
  EXPECT_GT(sim.state().base_pos[1], y0);
  EXPECT_EQ(sim.data()->xfrc_applied[6 * sim.model().index().base_body + 1], 150.0);
  // Frames of the twist: base_ang_vel is in the base frame (the gyro at the base origin agrees),
  // base_lin_vel in the world frame (the position's rate over one tick agrees).
  const auto before = sim.state();
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(before.base_ang_vel[a], before.imu_gyro[a], 1e-9);
  // The tilting part (x, y) is what differs between frames at 90 deg yaw.
  EXPECT_GT(std::hypot(before.base_ang_vel[0], before.base_ang_vel[1]), 1e-3);
  standFor(&sim, 1, &cmd_seq);
  for (int a = 0; a < 3; ++a) {
    const double rate = (sim.state().base_pos[a] - before.base_pos[a]) / sim.period();
    EXPECT_NEAR(rate, 0.5 * (before.base_lin_vel[a] + sim.state().base_lin_vel[a]), 2e-3) << a;
  }
  standFor(&sim, 4, &cmd_seq);
  EXPECT_EQ(sim.data()->xfrc_applied[6 * sim.model().index().base_body + 1], 0.0);
}

TEST(Simulator, NoiseIsSeededAndOnlyInTheSensors) {
  const auto sc = parseScenario(std::string(kFlat) + "noise: {seed: 4}\n");
  SimOptions seeded, other, off;
  other.seed = 5;
  off.noise = false;
  Simulator a(description(), sc, seeded), b(description(), sc, seeded), c(description(), sc, other),
      quiet(description(), sc, off);
  std::int64_t sa = 0, sb = 0, scq = 0, sq = 0;
  standFor(&a, 100, &sa);
  standFor(&b, 100, &sb);
  standFor(&c, 100, &scq);
  standFor(&quiet, 100, &sq);
  EXPECT_EQ(a.state().joint_pos[0], b.state().joint_pos[0]);
  EXPECT_EQ(a.state().imu_gyro[2], b.state().imu_gyro[2]);
  EXPECT_NE(a.state().joint_pos[0], c.state().joint_pos[0]);
  // The PD acts on true joint angles, so physics (the digest) does not see the noise.
  EXPECT_EQ(a.digest(), quiet.digest());
  EXPECT_EQ(a.digest(), c.digest());
  const double err = a.state().joint_pos[0] - quiet.state().joint_pos[0];
  EXPECT_NE(err, 0.0);
  EXPECT_LT(std::abs(err), 0.005);  // 10 sigma of 0.0005 rad
  EXPECT_EQ(a.state().base_pos[2], quiet.state().base_pos[2]);  // ground truth stays exact
}

TEST(Simulator, OnlyTerrainNearTheRobotTakesPartInCollisionAndItStillCarriesIt) {
  // Start in the middle of a stepping course: the feet stand on strips of the step there.
  const auto sc = parseScenario(std::string(kFlat) +
                                "start: {x: 3.2, y: 0.0, yaw_deg: 0}\n"
                                "terrain: [{type: stepping_course, seed: 7, start_x: 1.0, length: 6.0, width: 3.0,"
                                " spacing: [0.25, 1.0], height: [-0.16, 0.16], yaw_deg: [-15, 15]}]\n");
  Simulator sim(description(), sc, SimOptions{});
  const mjModel* m = sim.model().model();
  int active = 0, near_inactive = 0;
  for (size_t b = 0; b < sc.boxes.size(); ++b) {
    const int g = sim.model().index().terrain_geoms[b];
    const bool on = m->geom_contype[g] != 0;
    active += on;
    const double dx = sc.boxes[b].center[0] - 3.2, dy = sc.boxes[b].center[1];
    if (std::hypot(dx, dy) < 1.2 && !on) ++near_inactive;
  }
  EXPECT_GT(active, 20);
  EXPECT_LT(active, static_cast<int>(sc.boxes.size()) / 2);
  EXPECT_EQ(near_inactive, 0);
  std::int64_t cmd_seq = 0;
  standFor(&sim, 400, &cmd_seq);
  double total = 0;
  for (int leg = 0; leg < 4; ++leg) total += sim.state().foot_contact_force[leg];
  EXPECT_NEAR(total, description().totalMass() * 9.81, 10.0);
  EXPECT_FALSE(sim.fall().fell) << sim.fall().reason;
  EXPECT_GT(sim.state().base_pos[2], stride::scenario::terrainHeight(sc, 3.2, 0.0) + 0.45);
}
