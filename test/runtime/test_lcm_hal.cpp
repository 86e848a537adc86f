// The LCM HAL end to end: states in (valid and faulty), commands out, over udpm with ttl=0 on a
// port of this process (run inside a private network namespace by tools/test.sh).
#include <stride/runtime/lcm_hal.hpp>

#include <lcm/lcm-cpp.hpp>
#include <stride_lcm/channels.hpp>
#include <stride_lcm/joint_command_t.hpp>
#include <stride_lcm/robot_state_t.hpp>

#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <thread>

using namespace stride::runtime;

namespace {

std::string url() { return "udpm://239.255.76.67:" + std::to_string(20000 + getpid() % 10000) + "?ttl=0"; }

stride_lcm::robot_state_t state(std::int64_t seq) {
  stride_lcm::robot_state_t s{};
  s.seq = seq;
  s.utime = seq * 2500;
  s.base_quat[0] = 1;
  s.imu_quat[0] = 1;
  s.joint_pos[3] = 0.1 * static_cast<double>(seq);
  s.foot_contact[2] = true;
  return s;
}

struct CommandSink {
  std::vector<stride_lcm::joint_command_t> got;
  void on(const lcm::ReceiveBuffer*, const std::string&, const stride_lcm::joint_command_t* c) { got.push_back(*c); }
};

}  // namespace

TEST(LcmHal, ReadsValidStatesRejectsFaultyOnesAndWritesCommands) {
  LockstepClock clock;
  FrameCheckOptions o;
  LcmHal hal(url(), o, &clock);
  lcm::LCM peer(url());
  ASSERT_TRUE(peer.good());
  CommandSink sink;
  peer.subscribe(stride_lcm::channels::kCommand, &CommandSink::on, &sink);

  SensorFrame f;
  EXPECT_EQ(hal.read(&f, 20000000), ReadStatus::Timeout);  // nothing yet

  auto s1 = state(1);
  peer.publish(stride_lcm::channels::kState, &s1);
  ASSERT_EQ(hal.read(&f, 1000000000), ReadStatus::Fresh);
  EXPECT_EQ(f.seq, 1);
  EXPECT_DOUBLE_EQ(f.joint_pos[3], 0.1);
  EXPECT_TRUE(f.foot_contact[2]);

  // Faults: garbage, duplicate, older, NaN; then a good one.
  const char junk[] = "garbage";
  peer.publish(stride_lcm::channels::kState, junk, sizeof junk);
  peer.publish(stride_lcm::channels::kState, &s1);
  auto s0 = state(0);
  peer.publish(stride_lcm::channels::kState, &s0);
  auto nan = state(2);
  nan.base_lin_vel[1] = std::nan("");
  peer.publish(stride_lcm::channels::kState, &nan);
  auto s2 = state(2);
  peer.publish(stride_lcm::channels::kState, &s2);
  ASSERT_EQ(hal.read(&f, 1000000000), ReadStatus::Fresh);
  // The faulty ones may be handled in this read or the next poll; drain for a moment.
  SensorFrame extra;
  EXPECT_EQ(hal.read(&extra, 50000000), ReadStatus::Timeout);
  EXPECT_EQ(f.seq, 2);
  const HalCounters& c = hal.counters();
  EXPECT_EQ(c.accepted, 2);
  EXPECT_EQ(c.rejected[static_cast<int>(RejectReason::Malformed)], 1);
  EXPECT_EQ(c.rejected[static_cast<int>(RejectReason::Duplicate)], 1);
  EXPECT_EQ(c.rejected[static_cast<int>(RejectReason::OutOfOrder)], 1);
  EXPECT_EQ(c.rejected[static_cast<int>(RejectReason::NonFinite)], 1);

  CommandFrame cmd;
  cmd.state_seq = 2;
  cmd.mode = CommandFrame::Mode::TorquePd;
  cmd.tau_ff[5] = 12.5;
  cmd.kd.fill(1.0);
  clock.advanceTo(5000000);
  ASSERT_TRUE(hal.write(cmd));
  ASSERT_TRUE(hal.write(cmd));
  for (int i = 0; i < 50 && sink.got.size() < 2; ++i) peer.handleTimeout(20);
  ASSERT_EQ(sink.got.size(), 2u);
  EXPECT_EQ(sink.got[0].state_seq, 2);
  EXPECT_EQ(sink.got[0].mode, stride_lcm::joint_command_t::MODE_TORQUE_PD);
  EXPECT_DOUBLE_EQ(sink.got[0].tau_ff[5], 12.5);
  EXPECT_EQ(sink.got[0].utime, 5000);
  EXPECT_LT(sink.got[0].seq, sink.got[1].seq);  // strictly increasing per stream
  EXPECT_EQ(hal.counters().commands_sent, 2);
}
