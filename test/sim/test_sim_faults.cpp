// The sim side of the scenario's faults block, seen from the runtime's side of LCM: stride_sim in
// lockstep with this test as its peer. State drops (seq gaps at the drawn fraction, the same on
// every run), command delay (a command's torques show k ticks later), depth dropout windows (no
// frames inside), terrain offset (the depth points of flat ground lie at the offset), and the
// counters of the summary JSON.
#include <stride/robot/robot_description.hpp>
#include <stride_lcm/channels.hpp>
#include <stride_lcm/depth_points_t.hpp>
#include <stride_lcm/joint_command_t.hpp>
#include <stride_lcm/robot_state_t.hpp>

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <string>
#include <vector>

namespace {

const std::string kBin = std::string(STRIDE_BINARY_DIR) + "/bin/";

struct Peer {
  lcm::LCM lcm;
  stride::robot::JointVector q_nominal;
  std::vector<stride_lcm::robot_state_t> states;
  std::vector<double> depth_times, depth_mean_z;
  std::int64_t cmd_seq = 0;
  explicit Peer(const std::string& url) : lcm(url) {
    lcm.subscribe(stride_lcm::channels::kState, &Peer::onState, this);
    lcm.subscribe(stride_lcm::channels::kDepthFront, &Peer::onDepth, this);
    q_nominal = stride::robot::RobotDescription::fromUrdfFile(stride::robot::RobotDescription::defaultUrdfPath())
                    .nominalJoints();
  }
  void onState(const lcm::ReceiveBuffer*, const std::string&, const stride_lcm::robot_state_t* s) {
    if (states.empty() || s->seq > states.back().seq) states.push_back(*s);
  }
  // Mean world height of the valid points (flat ground: the perceived terrain height).
  void onDepth(const lcm::ReceiveBuffer*, const std::string&, const stride_lcm::depth_points_t* d) {
    const Eigen::Quaterniond q(d->sensor_quat[0], d->sensor_quat[1], d->sensor_quat[2], d->sensor_quat[3]);
    const Eigen::Vector3d p0(d->sensor_pos[0], d->sensor_pos[1], d->sensor_pos[2]);
    double sum = 0;
    int n = 0;
    for (const auto& p : d->points) {
      if (!std::isfinite(p[0])) continue;
      const Eigen::Vector3d w = p0 + q * Eigen::Vector3d(p[0], p[1], p[2]);
      if (w.z() > 0.2) continue;  // the robot's own legs, if any
      sum += w.z();
      ++n;
    }
    depth_times.push_back(static_cast<double>(d->utime) * 1e-6);
    depth_mean_z.push_back(n > 0 ? sum / n : NAN);
  }
  void answer(std::int64_t state_seq, bool pattern) {
    stride_lcm::joint_command_t c{};
    c.seq = ++cmd_seq;
    c.state_seq = state_seq;
    c.mode = stride_lcm::joint_command_t::MODE_TORQUE_PD;
    for (int i = 0; i < 12; ++i) {
      c.q_des[i] = q_nominal[i];
      c.kp[i] = pattern ? 0 : 300;
      c.kd[i] = pattern ? 0 : 8;
      c.tau_ff[i] = pattern ? 10.0 + i : 0.0;
    }
    lcm.publish(stride_lcm::channels::kCommand, &c);
  }
};

struct SimRun {
  nlohmann::json sim;
  std::vector<stride_lcm::robot_state_t> states;
  std::vector<double> depth_times, depth_mean_z;
  std::int64_t pattern_at = -1;
};

// Runs the scenario for `duration` s of sim time, answering every state; one pattern command
// answers the first state at or after seq 200.
SimRun runSim(const std::string& yaml, double duration) {
  static int counter = 0;
  const std::string dir = ::testing::TempDir();
  const std::string scenario = dir + "faults_" + std::to_string(getpid()) + "_" + std::to_string(++counter) + ".yaml";
  std::ofstream(scenario) << yaml;
  const std::string url = "udpm://239.255.76.67:" + std::to_string(21000 + (getpid() * 7 + counter * 97) % 29000) + "?ttl=0";
  const std::string out = scenario + ".json";
  Peer peer(url);
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, 1);
    const std::string d = std::to_string(duration);
    execl((kBin + "stride_sim").c_str(), "stride_sim", "--lcm-url", url.c_str(), "--scenario", scenario.c_str(),
          "--duration", d.c_str(), "--lockstep-timeout-s", "5", static_cast<char*>(nullptr));
    _exit(127);
  }
  SimRun r;
  size_t answered = 0;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  int st = 0;
  while (waitpid(pid, &st, WNOHANG) == 0 && std::chrono::steady_clock::now() < end) {
    peer.lcm.handleTimeout(10);
    while (answered < peer.states.size()) {
      const auto& s = peer.states[answered++];
      const bool pattern = r.pattern_at < 0 && s.seq >= 200;
      if (pattern) r.pattern_at = s.seq;
      peer.answer(s.seq, pattern);
    }
  }
  if (waitpid(pid, &st, WNOHANG) == 0) {
    kill(pid, SIGKILL);
    waitpid(pid, &st, 0);
  }
  std::ifstream f(out);
  std::string line, last;
  while (std::getline(f, line))
    if (!line.empty()) last = line;
  r.sim = nlohmann::json::parse(last, nullptr, false);
  r.states = peer.states;
  r.depth_times = peer.depth_times;
  r.depth_mean_z = peer.depth_mean_z;
  return r;
}

// The state after `seq` whose torques show the pattern command.
std::int64_t patternShownAt(const SimRun& r) {
  for (const auto& s : r.states) {
    if (s.seq <= r.pattern_at) continue;
    int match = 0;
    for (int i = 0; i < 12; ++i) match += std::abs(s.joint_tau[i] - (10.0 + i)) < 1e-9;
    if (match == 12) return s.seq;
  }
  return -1;
}

const char* kBase = "name: faults\nduration_s: 5\ngait: stand\nnoise: {seed: 3}\n";

}  // namespace

TEST(SimFaults, NoFaultsNothingInjected) {
  const SimRun r = runSim(kBase, 1.0);
  ASSERT_FALSE(r.sim.is_discarded());
  EXPECT_FALSE(r.sim["faults"]["enabled"].get<bool>());
  EXPECT_EQ(r.sim["faults"]["states_dropped"], 0);
  EXPECT_EQ(r.states.size(), 401u);
  EXPECT_EQ(patternShownAt(r), r.pattern_at + 1) << "no delay: the next state shows the command";
}

TEST(SimFaults, StateDropsAndCommandDelayAreInjectedAndCounted) {
  const std::string yaml = std::string(kBase) + "faults: {state_drop: 0.05, command_delay_ms: 20}\n";
  const SimRun a = runSim(yaml, 2.0);
  ASSERT_FALSE(a.sim.is_discarded());
  const auto& f = a.sim["faults"];
  EXPECT_TRUE(f["enabled"].get<bool>());
  const std::int64_t dropped = f["states_dropped"];
  // 800 draws at 5%: 40 expected, well inside [20, 65].
  EXPECT_GE(dropped, 20);
  EXPECT_LE(dropped, 65);
  EXPECT_EQ(static_cast<std::int64_t>(a.states.size()) + dropped, 801) << "every state not dropped arrived";
  EXPECT_EQ(a.sim["watchdog_trips"], 0) << "a dropped state is not a watchdog trip";
  EXPECT_EQ(f["command_delay_ticks"], 8);
  EXPECT_GT(f["commands_delayed"].get<int>(), 600);
  const std::int64_t shown = patternShownAt(a);
  ASSERT_GT(shown, 0);
  // Answering state n, it acts from tick n + 8: the first state showing it is n + 9 (or later if
  // that one was dropped).
  EXPECT_GE(shown, a.pattern_at + 9);
  EXPECT_LE(shown, a.pattern_at + 12);
  // The same drops on every run (seeded draws per tick): the same trajectory.
  const SimRun b = runSim(yaml, 2.0);
  EXPECT_EQ(b.sim["faults"]["states_dropped"], dropped);
  EXPECT_EQ(b.sim["trajectory_digest"], a.sim["trajectory_digest"]);
}

TEST(SimFaults, DepthDropoutWindowsAndTerrainOffset) {
  const std::string yaml =
      std::string(kBase) + "faults: {depth_dropouts: [{start_s: 0.5, duration_s: 0.5}], terrain_offset_m: 0.05}\n";
  const SimRun r = runSim(yaml, 1.6);
  ASSERT_FALSE(r.sim.is_discarded());
  const auto& f = r.sim["faults"];
  EXPECT_GT(f["depth_frames_dropped"].get<int>(), 4);  // 6 Hz, two cameras, 0.5 s
  EXPECT_GT(f["depth_frames_offset"].get<int>(), 4);
  ASSERT_GE(r.depth_times.size(), 5u);
  for (size_t k = 0; k < r.depth_times.size(); ++k) {
    EXPECT_FALSE(r.depth_times[k] >= 0.5 && r.depth_times[k] < 1.0) << "a frame inside the dropout at " << r.depth_times[k];
    // Flat ground seen 5 cm higher than it is.
    EXPECT_NEAR(r.depth_mean_z[k], 0.05, 0.01) << "frame at " << r.depth_times[k];
  }
}
