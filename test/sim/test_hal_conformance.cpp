// HAL conformance of a robot-side peer, checked through the LCM contract alone (channels,
// sequence numbers, timing, command semantics), here against stride_sim. Another peer: set
// STRIDE_HAL_PEER to a shell command that starts it ("--lcm-url URL" is appended); a robot
// driver runs the realtime checks, a simulator with STRIDE_HAL_PEER_LOCKSTEP=1 also the lockstep ones.
#include <stride/robot/robot_description.hpp>
#include <stride_lcm/channels.hpp>
#include <stride_lcm/joint_command_t.hpp>
#include <stride_lcm/robot_state_t.hpp>

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <deque>
#include <string>
#include <thread>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;
const std::string kBin = std::string(STRIDE_BINARY_DIR) + "/bin/";
const std::string kScenarios = std::string(STRIDE_SOURCE_DIR) + "/scenarios/";

std::string freshUrl() {
  static int counter = 0;
  const int port = 20000 + static_cast<int>((getpid() * 17 + ++counter * 211 + 7) % 30000);
  return "udpm://239.255.76.67:" + std::to_string(port) + "?ttl=0";
}

// The robot-side peer under test: stride_sim unless STRIDE_HAL_PEER names another command.
pid_t startPeer(const std::string& url, const std::vector<std::string>& sim_args) {
  std::vector<std::string> args;
  if (const char* custom = std::getenv("STRIDE_HAL_PEER")) {
    args = {"/bin/sh", "-c", std::string(custom) + " --lcm-url '" + url + "'"};
  } else {
    args = {kBin + "stride_sim", "--lcm-url", url, "--scenario", kScenarios + "stand.yaml", "--no-depth"};
    args.insert(args.end(), sim_args.begin(), sim_args.end());
  }
  const pid_t pid = fork();
  if (pid == 0) {
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    const int devnull = open("/dev/null", O_WRONLY);
    dup2(devnull, 1);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

void stopPeer(pid_t pid) {
  kill(pid, SIGTERM);
  int st = 0;
  waitpid(pid, &st, 0);
}

struct RuntimeSide {
  lcm::LCM lcm;
  std::deque<stride_lcm::robot_state_t> states;
  std::int64_t cmd_seq = 0;
  stride::robot::JointVector q_nominal;

  explicit RuntimeSide(const std::string& url) : lcm(url) {
    lcm.subscribe(stride_lcm::channels::kState, &RuntimeSide::onState, this);
    q_nominal = stride::robot::RobotDescription::fromUrdfFile(stride::robot::RobotDescription::defaultUrdfPath())
                    .nominalJoints();
  }
  void onState(const lcm::ReceiveBuffer*, const std::string&, const stride_lcm::robot_state_t* s) {
    states.push_back(*s);
  }
  // Waits up to timeout for a state; returns false on timeout.
  bool next(stride_lcm::robot_state_t* out, double timeout_s) {
    const auto end = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(timeout_s));
    while (states.empty()) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now()).count();
      if (left <= 0) return false;
      lcm.handleTimeout(static_cast<int>(left));
    }
    *out = states.front();
    states.pop_front();
    return true;
  }
  // The next state with a seq above `seen` (a peer may repeat a state before the first command).
  bool nextNew(std::int64_t seen, stride_lcm::robot_state_t* out, double timeout_s) {
    const auto end = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(timeout_s));
    while (Clock::now() < end) {
      if (!next(out, std::chrono::duration<double>(end - Clock::now()).count())) return false;
      if (out->seq > seen) return true;
    }
    return false;
  }
  stride_lcm::joint_command_t hold(std::int64_t state_seq) {
    stride_lcm::joint_command_t c{};
    c.utime = state_seq * 2500;
    c.seq = ++cmd_seq;
    c.state_seq = state_seq;
    c.mode = stride_lcm::joint_command_t::MODE_TORQUE_PD;
    for (int i = 0; i < 12; ++i) {
      c.q_des[i] = q_nominal[i];
      c.kp[i] = 300;
      c.kd[i] = 8;
    }
    return c;
  }
  void send(const stride_lcm::joint_command_t& c) { lcm.publish(stride_lcm::channels::kCommand, &c); }
};

void expectWellFormed(const stride_lcm::robot_state_t& s) {
  auto finite = [](const double* v, int n) {
    for (int i = 0; i < n; ++i)
      if (!std::isfinite(v[i])) return false;
    return true;
  };
  EXPECT_TRUE(finite(s.joint_pos, 12) && finite(s.joint_vel, 12) && finite(s.joint_tau, 12)) << s.seq;
  EXPECT_TRUE(finite(s.imu_quat, 4) && finite(s.imu_gyro, 3) && finite(s.imu_acc, 3)) << s.seq;
  EXPECT_TRUE(finite(s.base_pos, 3) && finite(s.base_quat, 4) && finite(s.base_lin_vel, 3) &&
              finite(s.base_ang_vel, 3))
      << s.seq;
  EXPECT_NEAR(std::hypot(std::hypot(s.imu_quat[0], s.imu_quat[1]), std::hypot(s.imu_quat[2], s.imu_quat[3])), 1.0,
              1e-6);
  EXPECT_NEAR(std::hypot(std::hypot(s.base_quat[0], s.base_quat[1]), std::hypot(s.base_quat[2], s.base_quat[3])),
              1.0, 1e-6);
  for (int leg = 0; leg < 4; ++leg) {
    EXPECT_GE(s.foot_contact_force[leg], 0.0);
    if (s.foot_contact[leg]) {
      EXPECT_GT(s.foot_contact_force[leg], 0.0);
    }
  }
  for (int i = 0; i < 12; ++i) EXPECT_LE(std::abs(s.joint_tau[i]), 80.0 + 1e-9);
}

}  // namespace

TEST(HalConformance, LockstepHandshakeSequenceAndTime) {
  if (std::getenv("STRIDE_HAL_PEER") && !std::getenv("STRIDE_HAL_PEER_LOCKSTEP"))
    GTEST_SKIP() << "the custom peer is not a lockstep simulator";
  const std::string url = freshUrl();
  RuntimeSide rt(url);
  const pid_t peer = startPeer(url, {"--duration", "1"});
  stride_lcm::robot_state_t s;
  ASSERT_TRUE(rt.next(&s, 10.0)) << "no state from the peer";
  ASSERT_EQ(s.seq, 0);
  std::int64_t seen = -1;
  for (int n = 0; n < 200; ++n) {
    ASSERT_EQ(s.seq, n);
    EXPECT_EQ(s.utime, n * 2500) << "state n carries sim time n * 2.5 ms";
    expectWellFormed(s);
    seen = s.seq;
    if (n == 50) {
      // Unanswered, the clock master does not advance (repeats of the same state are allowed).
      stride_lcm::robot_state_t extra;
      EXPECT_FALSE(rt.nextNew(seen, &extra, 0.15)) << "state " << extra.seq << " arrived without a command";
      // A command answering another state does not advance it either.
      rt.send(rt.hold(n - 1));
      EXPECT_FALSE(rt.nextNew(seen, &extra, 0.1));
      auto bad = rt.hold(n);
      bad.q_des[0] = std::nan("");
      rt.send(bad);
      EXPECT_FALSE(rt.nextNew(seen, &extra, 0.1)) << "a NaN command was applied";
    }
    if (n == 100) {
      // Torque limit: a huge feed-forward is clamped to 80 N m in what the next state reports.
      auto c = rt.hold(n);
      for (int i = 0; i < 12; ++i) {
        c.kp[i] = c.kd[i] = 0;
        c.tau_ff[i] = 1e4;
      }
      rt.send(c);
      ASSERT_TRUE(rt.nextNew(seen, &s, 5.0));
      for (int i = 0; i < 12; ++i) EXPECT_DOUBLE_EQ(s.joint_tau[i], 80.0);
      continue;
    }
    if (n == 101) {
      // Damping mode: torques oppose the joint velocities.
      auto c = rt.hold(n);
      c.mode = stride_lcm::joint_command_t::MODE_DAMPING;
      rt.send(c);
      ASSERT_TRUE(rt.nextNew(seen, &s, 5.0));
      int opposed = 0, moving = 0;
      for (int i = 0; i < 12; ++i) {
        if (std::abs(s.joint_vel[i]) < 1e-3) continue;
        ++moving;
        opposed += s.joint_tau[i] * s.joint_vel[i] <= 0.0;
      }
      EXPECT_GT(moving, 0);
      EXPECT_EQ(opposed, moving);
      continue;
    }
    rt.send(rt.hold(n));
    ASSERT_TRUE(rt.nextNew(seen, &s, 5.0)) << "no state after answering " << n;
  }
  stopPeer(peer);
}

TEST(HalConformance, RealtimeRateAndWatchdogDamping) {
  const std::string url = freshUrl();
  RuntimeSide rt(url);
  const pid_t peer = startPeer(url, {"--mode", "realtime", "--duration", "1.5"});
  stride_lcm::robot_state_t s;
  ASSERT_TRUE(rt.next(&s, 10.0));
  const auto t0 = Clock::now();
  const std::int64_t seq0 = s.seq;
  std::int64_t last = s.seq;
  int gaps = 0;
  // Answer for 0.5 s, then stop: the peer must go to damping (torques oppose velocities).
  while (std::chrono::duration<double>(Clock::now() - t0).count() < 0.5) {
    rt.send(rt.hold(s.seq));
    ASSERT_TRUE(rt.next(&s, 1.0));
    gaps += s.seq != last + 1;
    last = s.seq;
    expectWellFormed(s);
  }
  const double rate = static_cast<double>(last - seq0) / std::chrono::duration<double>(Clock::now() - t0).count();
  EXPECT_NEAR(rate, 400.0, 60.0) << "states per second";
  EXPECT_LE(gaps, 5) << "state seq gaps (lost datagrams)";
  // Silence; after the watchdog (<= 100 ms for any peer) damping holds.
  const auto stop = Clock::now();
  int checked = 0, opposed = 0, moving = 0;
  while (rt.next(&s, 1.0)) {
    if (std::chrono::duration<double>(Clock::now() - stop).count() < 0.1) continue;
    ++checked;
    for (int i = 0; i < 12; ++i) {
      if (std::abs(s.joint_vel[i]) < 1e-3) continue;
      ++moving;
      opposed += s.joint_tau[i] * s.joint_vel[i] <= 0.0;
    }
    if (checked >= 100) break;
  }
  EXPECT_GE(checked, 100);
  EXPECT_GT(moving, 50) << "the robot sags in damping, so joints move";
  EXPECT_EQ(opposed, moving);
  stopPeer(peer);
}
