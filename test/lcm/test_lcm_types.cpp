// The LCM contract: every stride_lcm type encoded in C++ decodes in Java from the lcm-spy jar
// (fingerprint checked by the Java constructor, all fields re-encoded byte for byte), and a
// publisher and a subscriber in two processes talk over udpm (inside tools/test.sh's namespace).
#include <lcm/lcm-cpp.hpp>
#include <stride_lcm/channels.hpp>
#include <stride_lcm/depth_points_t.hpp>
#include <stride_lcm/goal_t.hpp>
#include <stride_lcm/height_map_t.hpp>
#include <stride_lcm/joint_command_t.hpp>
#include <stride_lcm/plan_t.hpp>
#include <stride_lcm/robot_state_t.hpp>
#include <stride_lcm/solver_stats_t.hpp>
#include <stride_lcm/timing_samples_t.hpp>
#include <stride_lcm/timing_stats_t.hpp>

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <vector>

namespace fs = std::filesystem;

namespace {

// Deterministic values with a distinct bit pattern per field, so a swapped field shows.
struct Filler {
  std::mt19937_64 rng{2024};
  double d() { return std::uniform_real_distribution<double>(-1e3, 1e3)(rng); }
  int64_t i() { return static_cast<int64_t>(rng() >> 2); }
  int32_t i32() { return static_cast<int32_t>(rng() >> 40); }
  void fill(double& v) { v = d(); }
  void fill(float& v) { v = static_cast<float>(d()); }
  void fill(int64_t& v) { v = i(); }
  void fill(int32_t& v) { v = i32(); }
  void fill(int8_t& v) { v = static_cast<int8_t>(rng() & 1); }  // booleans
  void fill(std::string& s) { s = "str" + std::to_string(rng() % 1000); }
  template <typename T, size_t N>
  void fill(T (&a)[N]) {
    for (auto& x : a) fill(x);
  }
  template <typename T>
  void fill(std::vector<T>& v, size_t n) {
    v.resize(n);
    for (auto& x : v) fill(x);
  }
  template <typename T>
  void fill(std::vector<std::vector<T>>& v, size_t rows, size_t cols) {
    v.assign(rows, std::vector<T>(cols));
    for (auto& r : v)
      for (auto& x : r) fill(x);
  }
};

template <typename Msg>
std::vector<uint8_t> encode(const Msg& m) {
  std::vector<uint8_t> buf(static_cast<size_t>(m.getEncodedSize()));
  EXPECT_EQ(m.encode(buf.data(), 0, static_cast<int>(buf.size())), static_cast<int>(buf.size()));
  return buf;
}

std::map<std::string, std::vector<uint8_t>> encodedSamples(std::map<std::string, int64_t>* hashes) {
  Filler f;
  std::map<std::string, std::vector<uint8_t>> out;
  auto keep = [&](const std::string& name, const auto& msg) {
    out[name] = encode(msg);
    (*hashes)[name] = std::decay_t<decltype(msg)>::getHash();
  };
  {
    stride_lcm::robot_state_t m;
    f.fill(m.utime); f.fill(m.seq); f.fill(m.joint_pos); f.fill(m.joint_vel); f.fill(m.joint_tau);
    f.fill(m.imu_quat); f.fill(m.imu_gyro); f.fill(m.imu_acc); f.fill(m.base_pos); f.fill(m.base_quat);
    f.fill(m.base_lin_vel); f.fill(m.base_ang_vel); f.fill(m.foot_contact); f.fill(m.foot_contact_force);
    keep("robot_state_t", m);
  }
  {
    stride_lcm::joint_command_t m;
    f.fill(m.utime); f.fill(m.seq); f.fill(m.state_seq); m.mode = stride_lcm::joint_command_t::MODE_TORQUE_PD;
    f.fill(m.tau_ff); f.fill(m.q_des); f.fill(m.qd_des); f.fill(m.kp); f.fill(m.kd);
    keep("joint_command_t", m);
  }
  {
    stride_lcm::goal_t m;
    f.fill(m.utime); f.fill(m.seq); f.fill(m.x); f.fill(m.y); f.fill(m.yaw);
    keep("goal_t", m);
  }
  {
    stride_lcm::plan_t m;
    f.fill(m.utime); f.fill(m.seq); f.fill(m.mpc_cycle); f.fill(m.t_start); f.fill(m.dt);
    m.n_samples = 7;
    f.fill(m.base_pos, 7, 3); f.fill(m.base_rpy, 7, 3); f.fill(m.base_lin_vel, 7, 3); f.fill(m.base_ang_vel, 7, 3);
    f.fill(m.foot_pos, 7, 12); f.fill(m.foot_force, 7, 12); f.fill(m.contact, 7, 4);
    f.fill(m.first_phase_stance);
    for (auto& row : m.phase_durations) f.fill(row);
    keep("plan_t", m);
  }
  {
    stride_lcm::solver_stats_t m;
    f.fill(m.utime); f.fill(m.seq); f.fill(m.mpc_cycle); f.fill(m.initializer); f.fill(m.status);
    f.fill(m.accepted); f.fill(m.fallback); m.n_iter = 5; f.fill(m.cost, 5); f.fill(m.inf_pr, 5);
    f.fill(m.init_ms); f.fill(m.solve_ms); f.fill(m.plan_start); f.fill(m.n_variables); f.fill(m.n_constraints);
    f.fill(m.goal_clamped); f.fill(m.reason);
    keep("solver_stats_t", m);
  }
  {
    stride_lcm::timing_stats_t m;
    f.fill(m.utime); f.fill(m.seq); f.fill(m.thread_name); f.fill(m.period_ms); f.fill(m.ticks); f.fill(m.ticks_total);
    f.fill(m.deadline_misses); f.fill(m.deadline_misses_total); f.fill(m.overruns_skipped);
    f.fill(m.jitter_p50_ms); f.fill(m.jitter_p99_ms); f.fill(m.jitter_max_ms);
    f.fill(m.exec_p50_ms); f.fill(m.exec_p99_ms); f.fill(m.exec_max_ms);
    f.fill(m.rt_priority); f.fill(m.memory_locked); f.fill(m.cpu);
    keep("timing_stats_t", m);
  }
  {
    stride_lcm::timing_samples_t m;
    f.fill(m.utime); f.fill(m.seq); f.fill(m.thread_name); f.fill(m.period_ms); f.fill(m.first_tick);
    f.fill(m.dropped_total); m.n = 6; f.fill(m.release_ms, 6); f.fill(m.lateness_ms, 6); f.fill(m.exec_ms, 6);
    f.fill(m.missed, 6); f.fill(m.skipped, 6); f.fill(m.plan_age_ms, 6);
    keep("timing_samples_t", m);
  }
  {
    stride_lcm::height_map_t m;
    f.fill(m.utime); f.fill(m.seq); f.fill(m.map_time); f.fill(m.origin_x); f.fill(m.origin_y); f.fill(m.resolution);
    m.rows = 4; m.cols = 6; f.fill(m.height, 4, 6);
    keep("height_map_t", m);
  }
  {
    stride_lcm::depth_points_t m;
    f.fill(m.utime); f.fill(m.seq); f.fill(m.sensor_name); f.fill(m.sensor_pos); f.fill(m.sensor_quat);
    m.n_points = 9; f.fill(m.points, 9, 3);
    keep("depth_points_t", m);
  }
  return out;
}

std::vector<uint8_t> readBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), {});
}

std::string run(const std::string& cmd, int* status) {
  std::string out;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return out;
  char buf[4096];
  while (size_t n = fread(buf, 1, sizeof(buf), p)) out.append(buf, n);
  *status = pclose(p);
  return out;
}

}  // namespace

TEST(LcmContract, EveryTypeDecodesInJavaFromTheLcmSpyJar) {
  std::map<std::string, int64_t> hashes;
  const auto samples = encodedSamples(&hashes);
  ASSERT_EQ(samples.size(), 9u) << "a type was added to lcm_types/: add it to this test";
  const fs::path dir = fs::path(STRIDE_BINARY_DIR) / "test_lcm_java";
  fs::create_directories(dir);
  std::string cmd = std::string(STRIDE_JAVA) + " -cp " + STRIDE_JAVA_CP + " LcmDecodeCheck " + dir.string();
  for (const auto& [name, bytes] : samples) {
    std::ofstream(dir / (name + ".bin"), std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()),
                                                                   static_cast<std::streamsize>(bytes.size()));
    cmd += " " + name;
  }
  int status = -1;
  const std::string out = run(cmd + " 2>&1", &status);
  ASSERT_EQ(status, 0) << "java decode failed:\n" << out;
  for (const auto& [name, bytes] : samples) {
    const auto java_bytes = readBytes(dir / (name + ".java.bin"));
    EXPECT_EQ(java_bytes, bytes) << name << ": Java's re-encoding differs from C++'s encoding";
    char fp[32];
    std::snprintf(fp, sizeof(fp), "%llx", static_cast<unsigned long long>(hashes.at(name)));
    EXPECT_NE(out.find(name + " fingerprint=" + fp), std::string::npos)
        << name << ": expected fingerprint " << fp << " in Java's output:\n" << out;
  }
}

TEST(LcmContract, TwoProcessesOverUdpmOnLoopback) {
  // ttl=0: multicast never leaves the host; tools/test.sh also runs ctest in a private namespace.
  const std::string url = "udpm://239.255.76.67:7667?ttl=0";
  const int kCount = 20;
  std::string cmd = std::string(STRIDE_ECHO_PEER) + " '" + url + "' " + std::to_string(kCount) + " 20";
  FILE* peer = popen(cmd.c_str(), "r");
  ASSERT_NE(peer, nullptr);
  char line[64] = "";
  ASSERT_NE(fgets(line, sizeof(line), peer), nullptr) << "peer did not start";
  ASSERT_STREQ(line, "ready\n");

  lcm::LCM lc(url);
  ASSERT_TRUE(lc.good());
  std::vector<stride_lcm::goal_t> replies;
  struct H {
    std::vector<stride_lcm::goal_t>* r;
    void on(const lcm::ReceiveBuffer*, const std::string&, const stride_lcm::goal_t* g) { r->push_back(*g); }
  } h{&replies};
  lc.subscribe("STRIDE_TEST_PONG", &H::on, &h);
  int sent = 0;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(15);
  while (static_cast<int>(replies.size()) < kCount && std::chrono::steady_clock::now() < end) {
    if (sent < kCount && sent <= static_cast<int>(replies.size()) + 1) {
      stride_lcm::goal_t g{};
      g.seq = sent;
      g.x = 0.5 + sent;
      lc.publish("STRIDE_TEST_PING", &g);
      ++sent;
    }
    lc.handleTimeout(20);
  }
  const int status = pclose(peer);
  ASSERT_EQ(static_cast<int>(replies.size()), kCount) << "replies received over udpm";
  for (int k = 0; k < kCount; ++k) {
    EXPECT_EQ(replies[static_cast<size_t>(k)].seq, k);
    EXPECT_DOUBLE_EQ(replies[static_cast<size_t>(k)].x, 2.0 * (0.5 + k));
  }
  EXPECT_EQ(status, 0) << "peer exit status";
}
