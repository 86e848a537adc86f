// stride_sim as a process against stride_sim_pd_peer over LCM (udpm, ttl=0, a port of its own):
// lockstep standing without a fall, the same digest on two runs, command validation by reason,
// the lockstep and realtime watchdogs, CLI and scenario errors, and headless rendering.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

namespace {

const std::string kBin = std::string(STRIDE_BINARY_DIR) + "/bin/";
const std::string kScenarios = std::string(STRIDE_SOURCE_DIR) + "/scenarios/";

struct Proc {
  pid_t pid = -1;
  int out_fd = -1;
};

Proc spawn(const std::vector<std::string>& args) {
  int fds[2];
  if (pipe(fds) != 0) throw std::runtime_error("pipe");
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(fds[1], 1);
    close(fds[0]);
    close(fds[1]);
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  close(fds[1]);
  return {pid, fds[0]};
}

// Reads stdout to EOF (the process's end) and returns {exit code, stdout}.
std::pair<int, std::string> finish(const Proc& p) {
  std::string out;
  char buf[4096];
  ssize_t n;
  while ((n = read(p.out_fd, buf, sizeof buf)) > 0) out.append(buf, static_cast<size_t>(n));
  close(p.out_fd);
  int status = 0;
  waitpid(p.pid, &status, 0);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

nlohmann::json lastJsonLine(const std::string& out) {
  const size_t end = out.find_last_not_of('\n');
  const size_t start = out.rfind('\n', end);
  return nlohmann::json::parse(out.substr(start == std::string::npos ? 0 : start + 1, end + 1));
}

std::string freshUrl() {
  static int counter = 0;
  const int port = 20000 + static_cast<int>((getpid() * 13 + ++counter * 101) % 30000);
  return "udpm://239.255.76.67:" + std::to_string(port) + "?ttl=0";
}

struct SimRun {
  nlohmann::json sim;
  nlohmann::json peer;
  int sim_rc = -1;
};

// Starts the peer, then the simulator; waits for the simulator, then stops the peer.
SimRun runWithPeer(const std::vector<std::string>& sim_args, const std::vector<std::string>& peer_args = {}) {
  const std::string url = freshUrl();
  std::vector<std::string> pa{kBin + "stride_sim_pd_peer", "--lcm-url", url, "--exit-after-s", "120"};
  pa.insert(pa.end(), peer_args.begin(), peer_args.end());
  const Proc peer = spawn(pa);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  std::vector<std::string> sa{kBin + "stride_sim", "--lcm-url", url, "--max-wall-s", "120"};
  sa.insert(sa.end(), sim_args.begin(), sim_args.end());
  const auto [rc, out] = finish(spawn(sa));
  kill(peer.pid, SIGTERM);
  const auto [peer_rc, peer_out] = finish(peer);
  SimRun r;
  r.sim_rc = rc;
  if (peer_rc == 0) r.peer = lastJsonLine(peer_out);
  if (rc == 0) r.sim = lastJsonLine(out);
  return r;
}

}  // namespace

TEST(SimLockstep, StandsHoldsAPushAndRepeatsToTheLastBit) {
  const std::string traj = ::testing::TempDir() + "stride_sim_traj.csv";
  const std::vector<std::string> args{"--scenario", kScenarios + "stand_push.yaml", "--duration", "4.5",
                                      "--trajectory-out", traj};
  const SimRun a = runWithPeer(args);
  ASSERT_EQ(a.sim_rc, 0);
  const auto& j = a.sim;
  EXPECT_EQ(j["ticks"], 1800);
  EXPECT_EQ(j["completed"], true);
  EXPECT_EQ(j["commands_accepted"], 1800);
  EXPECT_EQ(j["commands_rejected"], 0);
  EXPECT_EQ(j["watchdog_trips"], 0);
  EXPECT_EQ(j["pushes_applied"], 1);
  EXPECT_TRUE(j["goal_distance_m"].is_null());
  EXPECT_EQ(j["noise"], true);
  // Depth at 6 Hz of sim time: front at ticks 0, 67, 134, 200, ... 1800 (28 frames), rear one
  // tick later (27 within 4.5 s).
  EXPECT_EQ(j["depth_frames"], 28 + 27);
  EXPECT_EQ(a.peer["depth_front"], 28);
  EXPECT_EQ(a.peer["depth_rear"], 27);
  EXPECT_GT(a.peer["depth_points_valid"].get<long long>(), 28 * 2 * 1000);
  EXPECT_EQ(a.peer["answered"], 1801);
  EXPECT_EQ(j["fell"], false) << j.dump();
  EXPECT_GT(j["final_base"]["z"].get<double>(), 0.4);
  // The 100 N lateral push moved the robot sideways but it stood.
  EXPECT_GT(j["final_base"]["y"].get<double>(), 0.005);
  std::ifstream csv(traj);
  int rows = 0;
  for (std::string line; std::getline(csv, line);) ++rows;
  EXPECT_EQ(rows, 1 + 1801);  // header + states 0..1800

  const SimRun b = runWithPeer(args);
  ASSERT_EQ(b.sim_rc, 0);
  EXPECT_EQ(a.sim["trajectory_digest"], b.sim["trajectory_digest"]);
  EXPECT_EQ(b.sim["commands_accepted"], 1800);
}

TEST(SimLockstep, RejectsInvalidCommandsByReason) {
  const SimRun r = runWithPeer({"--scenario", kScenarios + "stand.yaml", "--duration", "0.1"}, {"--bad-at-seq", "10"});
  ASSERT_EQ(r.sim_rc, 0);
  const auto& by = r.sim["rejected_by_reason"];
  EXPECT_EQ(by["non_finite"], 1);
  EXPECT_EQ(by["wrong_state_seq"], 1);
  EXPECT_EQ(by["bad_mode"], 1);
  EXPECT_EQ(by["bad_gain"], 1);
  EXPECT_EQ(by["out_of_order"], 1);
  EXPECT_EQ(r.sim["commands_rejected"], 5);
  EXPECT_EQ(r.sim["commands_accepted"], 40);
  EXPECT_EQ(r.sim["watchdog_trips"], 0);
}

TEST(SimLockstep, DeadPeerTripsTheWatchdogEveryTick) {
  const auto [rc, out] = finish(spawn({kBin + "stride_sim", "--lcm-url", freshUrl(), "--scenario",
                                       kScenarios + "stand.yaml", "--duration", "0.1", "--startup-timeout-s", "0.01",
                                       "--lockstep-timeout-s", "0.002"}));
  ASSERT_EQ(rc, 0);
  const auto j = lastJsonLine(out);
  EXPECT_EQ(j["ticks"], 40);
  EXPECT_EQ(j["watchdog_trips"], 40);
  EXPECT_EQ(j["damping_ticks"], 40);
  EXPECT_EQ(j["commands_accepted"], 0);
}

TEST(SimLockstep, SilentPeerAfterATripIsWaitedForOnlyBriefly) {
  // Commands until state 80, then silence: the first missing one is waited for 0.3 s, the
  // remaining 119 ticks 2 ms each (without --tripped-timeout-s they would take 36 s).
  const SimRun r = runWithPeer({"--scenario", kScenarios + "stand.yaml", "--duration", "0.5", "--lockstep-timeout-s",
                                "0.3", "--tripped-timeout-s", "0.002"},
                               {"--stop-at-seq", "80"});
  ASSERT_EQ(r.sim_rc, 0);
  EXPECT_EQ(r.sim["commands_accepted"], 80);
  EXPECT_EQ(r.sim["watchdog_trips"], 120);
  EXPECT_EQ(r.sim["damping_ticks"], 120);
  EXPECT_LT(r.sim["wall_time_s"].get<double>(), 3.0);
}

TEST(SimRealtime, StoppedCommandStreamLeadsToWatchdogDamping) {
  const SimRun r = runWithPeer({"--scenario", kScenarios + "stand.yaml", "--mode", "realtime", "--duration", "1.0"},
                            {"--stop-at-seq", "160"});
  ASSERT_EQ(r.sim_rc, 0);
  const auto& j = r.sim;
  EXPECT_EQ(j["ticks"], 400);
  // At least the trip when the stream stopped (a loaded machine may add short ones before).
  EXPECT_GE(j["watchdog_trips"].get<int>(), 1) << j.dump();
  EXPECT_GT(j["commands_accepted"].get<int>(), 100);
  // From about tick 164 on (10 ms after the last command) every tick is damped.
  EXPECT_GE(j["damping_ticks"].get<int>(), 400 - 170);
  EXPECT_LE(j["damping_ticks"].get<int>(), 400 - 100);
  // Real time: 1 s of sim took about 1 s of wall.
  EXPECT_GT(j["wall_time_s"].get<double>(), 0.95);
  EXPECT_LT(j["wall_time_s"].get<double>(), 2.0);
}

TEST(SimCli, BadArgumentsAndScenariosFailClearly) {
  auto [rc1, out1] = finish(spawn({kBin + "stride_sim", "--scenario", kScenarios + "stand.yaml", "--bogus"}));
  EXPECT_EQ(rc1, 2);
  auto [rc2, out2] = finish(spawn({kBin + "stride_sim", "--mode", "fast", "--scenario", kScenarios + "stand.yaml"}));
  EXPECT_EQ(rc2, 2);
  auto [rc3, out3] = finish(spawn({kBin + "stride_sim"}));
  EXPECT_EQ(rc3, 2);
  const std::string bad = ::testing::TempDir() + "stride_bad_scenario.yaml";
  std::ofstream(bad) << "name: x\nduration_s: 1\ngait: stand\nterrain: [{type: box, center: [0,0,0], size: [1,1]}]\n";
  auto [rc4, out4] = finish(spawn({kBin + "stride_sim", "--scenario", bad}));
  EXPECT_EQ(rc4, 3);
  auto [rc5, out5] = finish(spawn({kBin + "stride_sim", "--scenario", "/nonexistent.yaml"}));
  EXPECT_EQ(rc5, 3);
  auto [rc6, out6] = finish(spawn({kBin + "stride_sim", "--scenario", kScenarios + "stand.yaml", "--duration", "-1"}));
  EXPECT_EQ(rc6, 2);
}

TEST(SimRender, WritesPngFramesHeadless) {
  const std::string dir = ::testing::TempDir() + "stride_sim_frames";
  std::filesystem::remove_all(dir);
  const SimRun r = runWithPeer({"--scenario", kScenarios + "step_up_0.20.yaml", "--duration", "0.2", "--render-dir", dir,
                             "--render-every", "0.1", "--render-size", "320x240"});
  ASSERT_EQ(r.sim_rc, 0);
  EXPECT_EQ(r.sim["frames_rendered"], 3);
  EXPECT_NEAR(r.sim["goal_distance_m"].get<double>(), 3.0, 0.05);  // step_up's goal is 3 m ahead
  for (const char* f : {"frame_000000.png", "frame_000040.png", "frame_000080.png"}) {
    const auto p = std::filesystem::path(dir) / f;
    ASSERT_TRUE(std::filesystem::exists(p)) << p;
    std::ifstream in(p, std::ios::binary);
    char sig[8] = {};
    in.read(sig, 8);
    EXPECT_EQ(std::string(sig + 1, 3), "PNG");
    EXPECT_GT(std::filesystem::file_size(p), 2000u);
  }
}
