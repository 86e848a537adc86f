// The controller in closed loop with the simulator's physics (stride_sim_core, in process, no
// LCM): a foot lifted and put down where the plan expects the ground 4 cm too high. The contact
// regain of Sec. III-F must carry the foot down until it touches, with the robot on three legs.
#include <simulator.hpp>
#include <stride/scenario/scenario.hpp>
#include <stride/wbc/stand_reference.hpp>
#include <stride/wbc/whole_body_controller.hpp>

#include <gtest/gtest.h>

#include <cmath>

using namespace stride;
using namespace stride::wbc;

namespace {

WbcState toState(const stride_lcm::robot_state_t& m) {
  WbcState s;
  s.time = static_cast<double>(m.utime) * 1e-6;
  s.base_pos = Vec3(m.base_pos[0], m.base_pos[1], m.base_pos[2]);
  s.base_quat = Eigen::Quaterniond(m.base_quat[0], m.base_quat[1], m.base_quat[2], m.base_quat[3]).normalized();
  s.base_lin_vel = Vec3(m.base_lin_vel[0], m.base_lin_vel[1], m.base_lin_vel[2]);
  s.base_ang_vel = Vec3(m.base_ang_vel[0], m.base_ang_vel[1], m.base_ang_vel[2]);
  for (int j = 0; j < kNumJoints; ++j) {
    s.q[j] = m.joint_pos[j];
    s.qd[j] = m.joint_vel[j];
  }
  for (int l = 0; l < kNumLegs; ++l) s.foot_contact[l] = m.foot_contact[l];
  return s;
}

double smooth(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3 - 2 * x);
}

// Starts the stand reference at the first state; *foot0: where the lifted leg's foot is, *base_shift:
// 70% of the way over the support triangle of the other three feet (reached before lifting).
void startStandForThreeLegs(WholeBodyController& wbc, StandReference& stand, const WbcState& s, int leg, Vec3* foot0,
                            Vec3* base_shift) {
  const auto& model = wbc.updateModel(s);
  FootArray feet;
  for (int l = 0; l < kNumLegs; ++l) feet[l] = model.footPosition(l);
  stand.start(s.time, s, feet);
  *foot0 = feet[leg];
  *base_shift = Vec3((feet[1].x() + feet[2].x() + feet[3].x()) / 3 - stand.nominalBasePos().x(),
                     (feet[1].y() + feet[2].y() + feet[3].y()) / 3 - stand.nominalBasePos().y(), 0.0) * 0.7;
}

stride_lcm::joint_command_t torqueCommand(const WbcOutput& out, std::int64_t seq, std::int64_t state_seq) {
  stride_lcm::joint_command_t c{};
  c.seq = seq;
  c.state_seq = state_seq;
  c.mode = stride_lcm::joint_command_t::MODE_TORQUE_PD;
  for (int j = 0; j < kNumJoints; ++j) {
    c.tau_ff[j] = out.tau[j];
    c.q_des[j] = out.q_des[j];
    c.qd_des[j] = out.qd_des[j];
    c.kp[j] = out.kp[j];
    c.kd[j] = out.kd[j];
  }
  return c;
}

}  // namespace

TEST(WbcClosedLoop, LateTouchdownIsRegainedOnThreeLegs) {
  const auto d = robot::RobotDescription::fromUrdfFile(robot::RobotDescription::defaultUrdfPath());
  const scenario::Scenario sc = scenario::parseScenario("name: regain\nduration_s: 4\ngait: stand\n");
  sim::SimOptions so;
  so.noise = false;
  sim::Simulator simulator(d, sc, so);
  WholeBodyController wbc(d, ControllerModel::build(d), WbcGains{}, 0.0025);
  StandMotion mo;
  mo.stand_up_duration_s = 0.5;
  StandReference stand(d, mo);

  const int leg = 0;  // LF
  Vec3 foot0 = Vec3::Zero(), base_shift = Vec3::Zero();
  bool touched_after_regain = false;
  double touch_time = -1, min_foot_z_in_regain = 1e9;
  int regain_ticks = 0;
  std::int64_t seq = 0;
  for (int k = 0; k <= static_cast<int>(3.0 / 0.0025); ++k) {
    const auto& m = simulator.state();
    const WbcState s = toState(m);
    if (!stand.started()) startStandForThreeLegs(wbc, stand, s, leg, &foot0, &base_shift);
    WbcReference r;
    stand.sample(s.time, &r);
    const double t = s.time;
    r.base_pos += smooth((t - 0.5) / 0.6) * base_shift;
    // Swing 1.3 .. 1.7 s: up 6 cm and down to a touchdown 4 cm above the real ground.
    const double ts = (t - 1.3) / 0.4;
    if (ts >= 0 && ts < 1) {
      const double h = 0.06 * std::sin(M_PI * ts) + 0.04 * smooth(ts);
      const double dh = (0.06 * M_PI * std::cos(M_PI * ts) + 0.04 * 6 * ts * (1 - ts)) / 0.4;
      r.contact[leg] = false;
      r.foot_force[leg].setZero();
      r.foot_pos[leg] = foot0 + Vec3(0, 0, h);
      r.foot_vel[leg] = Vec3(0, 0, dh);
      r.touchdown_speed[leg] = 0.15;
    } else if (ts >= 1) {
      r.foot_pos[leg] = foot0 + Vec3(0, 0, 0.04);  // the plan's (wrong) touchdown point
    }
    for (int l = 1; l < kNumLegs; ++l)
      if (ts >= 0 && ts < 1) r.foot_force[l] = Vec3(0, 0, d.totalMass() * 9.81 / 3);
    const WbcOutput& out = wbc.tick(s, r);
    ASSERT_TRUE(out.solved) << "t " << t;
    if (wbc.contacts().mode(leg) == FootMode::Regain) {
      ++regain_ticks;
      min_foot_z_in_regain = std::min(min_foot_z_in_regain, wbc.model().footPosition(leg).z());
    }
    if (ts >= 1 && regain_ticks > 0 && s.foot_contact[leg] && !touched_after_regain) {
      touched_after_regain = true;
      touch_time = t;
    }
    const stride_lcm::joint_command_t c = torqueCommand(out, ++seq, m.seq);
    ASSERT_EQ(simulator.accept(c, m.seq, m.seq), sim::CommandVerdict::Accepted);
    simulator.tick();
  }
  EXPECT_FALSE(simulator.fall().fell) << simulator.fall().reason;
  EXPECT_EQ(wbc.contacts().regainEvents(), 1);
  EXPECT_GT(regain_ticks, 10);  // it really had to go down
  ASSERT_TRUE(touched_after_regain);
  // 4 cm at >= 0.15 m/s: contact within about 0.3 s of the planned touchdown at 1.7 s.
  EXPECT_LT(touch_time, 2.05);
  EXPECT_EQ(wbc.contacts().mode(leg), FootMode::Stance);
  EXPECT_LT(min_foot_z_in_regain, foot0.z() + 0.01);
  EXPECT_EQ(wbc.failedSolves(), 0);
  std::printf("regain: %d ticks in regain, contact at %.4f s (planned touchdown 1.7 s)\n", regain_ticks, touch_time);
}

namespace {

// LF lifted and sent to a point out of its reach (far behind the hip, in the air) while the
// robot stands on three legs. Returns the closest the knee came to straight, on its nominal side
// (negative: it flipped through the singularity).
double kneeDepthReachingOutOfWorkspace(const WbcGains& gains, bool* fell) {
  const auto d = robot::RobotDescription::fromUrdfFile(robot::RobotDescription::defaultUrdfPath());
  const scenario::Scenario sc = scenario::parseScenario("name: reach\nduration_s: 4\ngait: stand\n");
  sim::SimOptions so;
  so.noise = false;
  sim::Simulator simulator(d, sc, so);
  WholeBodyController wbc(d, ControllerModel::build(d), gains, 0.0025);
  StandMotion mo;
  mo.stand_up_duration_s = 0.5;
  StandReference stand(d, mo);
  const int leg = 0;
  const double side = d.nominalJoints()[2] > 0 ? 1.0 : -1.0;
  Vec3 foot0 = Vec3::Zero(), base_shift = Vec3::Zero();
  double min_depth = 1e9;
  std::int64_t seq = 0;
  for (int k = 0; k <= static_cast<int>(2.5 / 0.0025); ++k) {
    const auto& m = simulator.state();
    const WbcState s = toState(m);
    if (!stand.started()) startStandForThreeLegs(wbc, stand, s, leg, &foot0, &base_shift);
    WbcReference r;
    stand.sample(s.time, &r);
    r.base_pos += smooth((s.time - 0.5) / 0.6) * base_shift;
    const double ts = (s.time - 1.3) / 0.3;
    if (ts >= 0) {
      r.contact[leg] = false;
      r.foot_force[leg].setZero();
      r.foot_pos[leg] = foot0 + smooth(ts) * Vec3(-0.5, 0.0, 0.06);  // ~0.1 m beyond the leg's reach
      for (int l = 1; l < kNumLegs; ++l) r.foot_force[l] = Vec3(0, 0, d.totalMass() * 9.81 / 3);
    }
    const WbcOutput& out = wbc.tick(s, r);
    if (ts >= 0) min_depth = std::min(min_depth, side * s.q[3 * leg + 2]);
    const stride_lcm::joint_command_t c = torqueCommand(out, ++seq, m.seq);
    if (simulator.accept(c, m.seq, m.seq) != sim::CommandVerdict::Accepted) break;
    simulator.tick();
  }
  *fell = simulator.fall().fell;
  return min_depth;
}

}  // namespace

// Real time showed it (a stance leg over-extended, then lifted): a swing reference out of reach
// straightens the knee through 0 rad, where ANYmal's knee flips and flails at the torque limit.
TEST(WbcClosedLoop, KneeGuardKeepsAnOverreachingLegBent) {
  WbcGains off;
  off.w_knee_guard = 0.0;
  bool fell_off = false, fell_on = false;
  const double depth_off = kneeDepthReachingOutOfWorkspace(off, &fell_off);
  const double depth_on = kneeDepthReachingOutOfWorkspace(WbcGains{}, &fell_on);
  std::printf("closest to straight: %.3f rad without the guard, %.3f rad with it\n", depth_off, depth_on);
  EXPECT_LT(depth_off, 0.05) << "the target must be out of reach for the test to mean anything";
  EXPECT_GT(depth_on, 0.10);
  EXPECT_FALSE(fell_on);
}
