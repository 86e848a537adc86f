// Fuzzed LCM input against both processes: stride_sim (real time) and stride_onboard --gait stand
// (real time) run against each other while this test publishes random, truncated, bit-flipped and
// poisoned payloads on every stride channel (the ones each process subscribes to: STRIDE_COMMAND
// for the sim, STRIDE_STATE for the onboard; and the others, which nobody must mind), plus raw UDP
// datagrams with LCM headers (short and fragmented) on the group's port. Both must survive, keep
// publishing and keep controlling (the onboard still sends torque commands the sim accepts after
// the fuzz), and count what they rejected.
//
// Fixed seed, ~12 s of fuzz by default: STRIDE_FUZZ_SECONDS and STRIDE_FUZZ_SEED change them
// (longer runs: docs/security.md). STRIDE_FUZZ_LCM_FRAGMENTS=1 adds forged LCM fragment headers,
// which crash liblcm 1.3.1 itself (docs/security.md).
#include <stride/runtime/lcm_decode.hpp>
#include <stride_lcm/channels.hpp>
#include <stride_lcm/depth_points_t.hpp>
#include <stride_lcm/goal_t.hpp>
#include <stride_lcm/joint_command_t.hpp>
#include <stride_lcm/robot_state_t.hpp>
#include <stride_lcm/timing_stats_t.hpp>

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;
const std::string kBin = std::string(STRIDE_BINARY_DIR) + "/bin/";
const std::string kScenario = std::string(STRIDE_SOURCE_DIR) + "/scenarios/stand.yaml";

double envDouble(const char* name, double fallback) {
  const char* v = std::getenv(name);
  return v ? std::atof(v) : fallback;
}

struct Process {
  pid_t pid = -1;
  std::string out_path;
};

Process spawn(const std::vector<std::string>& args, const std::string& out_path) {
  Process p;
  p.out_path = out_path;
  p.pid = fork();
  if (p.pid == 0) {
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    const int fd = open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, 1);
    const int err = open((out_path + ".err").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(err, 2);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return p;
}

bool alive(const Process& p) { return waitpid(p.pid, nullptr, WNOHANG) == 0; }

// Waits for the exit (SIGKILL after the timeout); returns the wait status and the last JSON line.
std::pair<int, nlohmann::json> finish(const Process& p, double timeout_s) {
  const auto end = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(timeout_s));
  int st = 0;
  while (waitpid(p.pid, &st, WNOHANG) == 0) {
    if (Clock::now() > end) {
      kill(p.pid, SIGKILL);
      waitpid(p.pid, &st, 0);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::ifstream f(p.out_path);
  std::string line, last;
  while (std::getline(f, line))
    if (!line.empty()) last = line;
  return {st, nlohmann::json::parse(last, nullptr, false)};
}

// What the real processes publish, heard by the test (fuzz copies are told apart by plausibility).
struct Monitor {
  std::mutex m;
  std::int64_t real_state_seq = -1, states = 0;
  std::int64_t commands = 0, torque_commands = 0, timing = 0;
  void onState(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    stride_lcm::robot_state_t s;
    if (stride::runtime::decodeUntrusted(&s, rbuf->data, static_cast<int>(rbuf->data_size)) < 0) return;
    std::lock_guard<std::mutex> lock(m);
    // The sim's stream: the next seqs after the last one (fuzzed copies rarely land there).
    if (real_state_seq < 0 || (s.seq > real_state_seq && s.seq <= real_state_seq + 40)) {
      real_state_seq = s.seq;
      ++states;
    }
  }
  void onCommand(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    stride_lcm::joint_command_t c;
    if (stride::runtime::decodeUntrusted(&c, rbuf->data, static_cast<int>(rbuf->data_size)) < 0) return;
    std::lock_guard<std::mutex> lock(m);
    if (c.state_seq < real_state_seq - 40 || c.state_seq > real_state_seq) return;
    ++commands;
    torque_commands += c.mode == stride_lcm::joint_command_t::MODE_TORQUE_PD;
  }
  void onTiming(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    stride_lcm::timing_stats_t t;
    if (stride::runtime::decodeUntrusted(&t, rbuf->data, static_cast<int>(rbuf->data_size)) < 0) return;
    std::lock_guard<std::mutex> lock(m);
    timing += t.thread_name == "wbc";
  }
  struct Snapshot {
    std::int64_t states, commands, torque_commands, timing;
  };
  Snapshot snapshot() {
    std::lock_guard<std::mutex> lock(m);
    return {states, commands, torque_commands, timing};
  }
};

template <typename T>
std::vector<std::uint8_t> encode(const T& msg) {
  std::vector<std::uint8_t> b(static_cast<size_t>(msg.getEncodedSize()));
  msg.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}

class Fuzzer {
 public:
  Fuzzer(std::uint64_t seed, lcm::LCM* lcm, int port, bool fragments) : rng_(seed), lcm_(lcm), fragments_(fragments) {
    udp_ = socket(AF_INET, SOCK_DGRAM, 0);
    unsigned char ttl = 0, loop = 1;
    setsockopt(udp_, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof ttl);
    setsockopt(udp_, IPPROTO_IP, IP_MULTICAST_LOOP, &loop, sizeof loop);
    group_.sin_family = AF_INET;
    group_.sin_port = htons(static_cast<std::uint16_t>(port));
    inet_pton(AF_INET, "239.255.76.67", &group_.sin_addr);
    templates();
  }
  ~Fuzzer() { close(udp_); }

  // One fuzz message; the kind is counted.
  void once() {
    const int kind = pick(0, 9);
    const std::string& channel = channels_[static_cast<size_t>(pick(0, static_cast<int>(channels_.size()) - 1))];
    // Weighted towards the two subscribed channels.
    const std::string& target = pick(0, 2) == 0 ? channel : (pick(0, 1) ? std::string(stride_lcm::channels::kState)
                                                                          : std::string(stride_lcm::channels::kCommand));
    std::vector<std::uint8_t> b;
    switch (kind) {
      case 0:  // random bytes, mostly short
        b = randomBytes(pick(0, 1) ? pick(0, 64) : pick(0, 1500));
        publish(target, b, "random");
        break;
      case 1:  // the right type's fingerprint and garbage after it
        b = templateFor(target);
        for (size_t i = 8; i < b.size(); ++i) b[i] = static_cast<std::uint8_t>(rng_());
        publish(target, b, "garbage_body");
        break;
      case 2:  // truncated
        b = templateFor(target);
        b.resize(static_cast<size_t>(pick(0, static_cast<int>(b.size()) - 1)));
        publish(target, b, "truncated");
        break;
      case 3:  // a few flipped bits
        b = templateFor(target);
        for (int k = pick(1, 6); k > 0; --k) b[static_cast<size_t>(pick(0, static_cast<int>(b.size()) - 1))] ^= static_cast<std::uint8_t>(1u << pick(0, 7));
        publish(target, b, "bit_flips");
        break;
      case 4:  // one double poisoned (NaN, Inf, huge, denormal, negative zero) at a random offset
        b = templateFor(target);
        poisonDouble(&b);
        publish(target, b, "poisoned_value");
        break;
      case 5:  // longer than the type: trailing bytes
        b = templateFor(target);
        for (int k = pick(1, 2000); k > 0; --k) b.push_back(static_cast<std::uint8_t>(rng_()));
        publish(target, b, "trailing_bytes");
        break;
      case 6:  // a state or command with plausible fields but forged seq / utime / state_seq
        forged(target);
        break;
      case 7:  // a variable-length type with a lying length (depth points, huge n)
        b = templateFor(stride_lcm::channels::kDepthFront);
        if (b.size() > 8 + 16 + 8) {
          const size_t at = b.size() >= 4 ? static_cast<size_t>(pick(8, static_cast<int>(b.size()) - 4)) : 8;
          const std::uint32_t huge = static_cast<std::uint32_t>(pick(0, 1) ? 0x7fffffff : 0x80000000u);
          std::memcpy(&b[at], &huge, 4);
        }
        publish(target, b, "bad_length");
        break;
      case 8:  // raw UDP: random datagram, or a short-message LCM header with a random rest
        rawUdp(false);
        break;
      default:  // raw UDP: LCM fragment headers with random sizes, offsets and counts (opt-in)
        rawUdp(fragments_);
        break;
    }
  }
  std::map<std::string, std::int64_t> counts;

 private:
  int pick(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng_); }
  std::vector<std::uint8_t> randomBytes(int n) {
    std::vector<std::uint8_t> b(static_cast<size_t>(n));
    for (auto& x : b) x = static_cast<std::uint8_t>(rng_());
    return b;
  }
  void publish(const std::string& channel, const std::vector<std::uint8_t>& b, const char* kind) {
    lcm_->publish(channel, b.data(), static_cast<unsigned>(b.size()));
    ++counts[kind];
  }
  void templates() {
    stride_lcm::robot_state_t s{};
    s.imu_quat[0] = s.base_quat[0] = 1;
    s.base_pos[2] = 0.5;
    tmpl_[stride_lcm::channels::kState] = encode(s);
    stride_lcm::joint_command_t c{};
    c.mode = stride_lcm::joint_command_t::MODE_TORQUE_PD;
    tmpl_[stride_lcm::channels::kCommand] = encode(c);
    stride_lcm::goal_t g{};
    tmpl_[stride_lcm::channels::kGoal] = encode(g);
    stride_lcm::depth_points_t d{};
    d.sensor_name = "front";
    d.n_points = 3;
    d.points.assign(3, {0.f, 0.f, 1.f});
    tmpl_[stride_lcm::channels::kDepthFront] = encode(d);
    tmpl_[stride_lcm::channels::kDepthRear] = encode(d);
    stride_lcm::timing_stats_t t{};
    t.thread_name = "wbc";
    tmpl_[stride_lcm::channels::kTiming] = encode(t);
    for (const char* ch : {stride_lcm::channels::kState, stride_lcm::channels::kCommand, stride_lcm::channels::kGoal,
                           stride_lcm::channels::kDepthFront, stride_lcm::channels::kDepthRear, stride_lcm::channels::kPlan,
                           stride_lcm::channels::kSolverStats, stride_lcm::channels::kTiming,
                           stride_lcm::channels::kTimingSamples, stride_lcm::channels::kHeightMap})
      channels_.push_back(ch);
  }
  std::vector<std::uint8_t> templateFor(const std::string& channel) {
    const auto it = tmpl_.find(channel);
    return it != tmpl_.end() ? it->second : tmpl_[stride_lcm::channels::kState];
  }
  void poisonDouble(std::vector<std::uint8_t>* b) {
    if (b->size() < 16) return;
    const double values[] = {std::numeric_limits<double>::quiet_NaN(), INFINITY, -INFINITY, 1e300, -1e300, 4.9e-324, -0.0};
    const double v = values[pick(0, 6)];
    std::uint64_t bits;
    std::memcpy(&bits, &v, 8);
    const size_t at = static_cast<size_t>(pick(8, static_cast<int>(b->size()) - 8));
    for (int k = 0; k < 8; ++k) (*b)[at + static_cast<size_t>(k)] = static_cast<std::uint8_t>(bits >> (56 - 8 * k));  // big endian
  }
  void forged(const std::string& channel) {
    const std::int64_t forged_values[] = {std::numeric_limits<std::int64_t>::max(), std::numeric_limits<std::int64_t>::min(),
                                          -1, 0, 1000000000, static_cast<std::int64_t>(rng_() >> 1)};
    if (channel == stride_lcm::channels::kCommand) {
      stride_lcm::joint_command_t c{};
      c.seq = forged_values[pick(0, 5)];
      c.state_seq = forged_values[pick(0, 5)];
      c.mode = static_cast<std::int8_t>(pick(-2, 3));
      for (int i = 0; i < 12; ++i) c.tau_ff[i] = pick(0, 1) ? 1e9 : 0.0;
      lcm_->publish(channel, &c);
    } else {
      stride_lcm::robot_state_t s{};
      s.seq = forged_values[pick(0, 5)];
      s.utime = forged_values[pick(0, 5)];
      s.imu_quat[0] = s.base_quat[0] = pick(0, 1);
      s.base_pos[2] = 0.5;
      lcm_->publish(stride_lcm::channels::kState, &s);
    }
    ++counts["forged_seq_or_time"];
  }
  void rawUdp(bool fragment) {
    std::vector<std::uint8_t> b;
    auto be32 = [&](std::uint32_t v) {
      for (int k = 3; k >= 0; --k) b.push_back(static_cast<std::uint8_t>(v >> (8 * k)));
    };
    auto be16 = [&](std::uint16_t v) {
      b.push_back(static_cast<std::uint8_t>(v >> 8));
      b.push_back(static_cast<std::uint8_t>(v));
    };
    if (!fragment && pick(0, 1)) {
      b = randomBytes(pick(0, 1400));
      ++counts["udp_random"];
    } else if (!fragment) {
      be32(0x4c433032);  // "LC02" short message
      be32(static_cast<std::uint32_t>(rng_()));
      const std::string ch = pick(0, 1) ? stride_lcm::channels::kState : stride_lcm::channels::kCommand;
      if (pick(0, 3)) b.insert(b.end(), ch.begin(), ch.end());  // sometimes without a terminator below
      if (pick(0, 3)) b.push_back(0);
      const auto rest = randomBytes(pick(0, 600));
      b.insert(b.end(), rest.begin(), rest.end());
      ++counts["udp_lcm_short"];
    } else {
      be32(0x4c433033);  // "LC03" fragment
      be32(static_cast<std::uint32_t>(pick(0, 3)));  // few sequence numbers: fragments collide
      const std::uint32_t sizes[] = {0u, 1u, 100u, 70000u, 0x7fffffffu, 0xffffffffu, static_cast<std::uint32_t>(rng_())};
      be32(sizes[pick(0, 6)]);                     // message size
      be32(sizes[pick(0, 6)]);                     // fragment offset
      be16(static_cast<std::uint16_t>(pick(0, 3)));  // fragment number
      be16(static_cast<std::uint16_t>(pick(0, 1) ? pick(0, 4) : pick(0, 65535)));  // fragments in message
      const std::string ch = stride_lcm::channels::kState;
      if (pick(0, 1)) {
        b.insert(b.end(), ch.begin(), ch.end());
        b.push_back(0);
      }
      const auto rest = randomBytes(pick(0, 1400));
      b.insert(b.end(), rest.begin(), rest.end());
      ++counts["udp_lcm_fragment"];
    }
    sendto(udp_, b.data(), b.size(), 0, reinterpret_cast<const sockaddr*>(&group_), sizeof group_);
  }

  std::mt19937_64 rng_;
  lcm::LCM* lcm_;
  bool fragments_;
  int udp_ = -1;
  sockaddr_in group_{};
  std::map<std::string, std::vector<std::uint8_t>> tmpl_;
  std::vector<std::string> channels_;
};

// Kills the children still running when a test ends early (a failed ASSERT).
struct Children {
  std::vector<pid_t> pids;
  ~Children() {
    for (pid_t p : pids)
      if (waitpid(p, nullptr, WNOHANG) == 0) {
        kill(p, SIGKILL);
        waitpid(p, nullptr, 0);
      }
  }
};

std::int64_t sumOf(const nlohmann::json& by_reason) {
  std::int64_t n = 0;
  for (const auto& [k, v] : by_reason.items()) n += v.get<std::int64_t>();
  return n;
}

}  // namespace

// gait "stand": the WBC alone; "trot": also the MPC and perception threads, which subscribe to
// the depth channels (a forged string length there ended the process before raw decoding).
void fuzzAgainst(const std::string& gait, double default_fuzz_s) {
  const double fuzz_s = envDouble("STRIDE_FUZZ_SECONDS", default_fuzz_s);
  const auto seed = static_cast<std::uint64_t>(envDouble("STRIDE_FUZZ_SEED", 1.0));
  const int port = 20000 + static_cast<int>((getpid() * 31 + 11) % 30000);
  const std::string url = "udpm://239.255.76.67:" + std::to_string(port) + "?ttl=0";
  const std::string tmp = ::testing::TempDir() + "fuzz_" + std::to_string(getpid());
  const double run_s = fuzz_s + 8.0;

  lcm::LCM lcm(url);
  ASSERT_TRUE(lcm.good());
  lcm::LCM listen(url);
  ASSERT_TRUE(listen.good());
  Monitor monitor;
  listen.subscribe(stride_lcm::channels::kState, &Monitor::onState, &monitor);
  listen.subscribe(stride_lcm::channels::kCommand, &Monitor::onCommand, &monitor);
  listen.subscribe(stride_lcm::channels::kTiming, &Monitor::onTiming, &monitor);
  std::atomic<bool> stop{false};
  std::thread listener([&] {
    while (!stop.load()) listen.handleTimeout(20);
  });

  const Process sim = spawn({kBin + "stride_sim", "--lcm-url", url, "--scenario", kScenario, "--mode", "realtime",
                             "--no-depth", "--duration", std::to_string(run_s + 30), "--max-wall-s", std::to_string(run_s + 30)},
                            tmp + "_sim.out");
  Children children;
  children.pids.push_back(sim.pid);
  const Process onboard = spawn({kBin + "stride_onboard", "--lcm-url", url, "--scenario", kScenario, "--gait", gait,
                                 "--mode", "realtime", "--duration", "0", "--stream-end-timeout-s", "2"},
                                tmp + "_onboard.out");
  children.pids.push_back(onboard.pid);
  // Both up: states and torque commands flowing.
  const auto up_deadline = Clock::now() + std::chrono::seconds(20);
  while (Clock::now() < up_deadline && monitor.snapshot().torque_commands < 400)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_GE(monitor.snapshot().torque_commands, 400) << "the runtime never commanded the sim";

  // liblcm 1.3.1's receive thread segfaults on forged fragment headers (docs/security.md): no
  // process of stride can survive those, so they are sent only on request.
  const bool fragments = envDouble("STRIDE_FUZZ_LCM_FRAGMENTS", 0.0) > 0;
  Fuzzer fuzzer(seed, &lcm, port, fragments);
  std::int64_t sent = 0;
  const auto fuzz_end = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(fuzz_s));
  while (Clock::now() < fuzz_end) {
    // Bursts of 10 every 10 ms: about 1000 messages per second beside the 800 real ones.
    for (int k = 0; k < 10; ++k, ++sent) fuzzer.once();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    ASSERT_TRUE(alive(sim)) << "stride_sim died during the fuzz (after " << sent << " messages)";
    ASSERT_TRUE(alive(onboard)) << "stride_onboard died during the fuzz (after " << sent << " messages)";
  }
  // After the fuzz: both still publishing, the runtime still commanding torques (no lock-out).
  const auto before = monitor.snapshot();
  std::this_thread::sleep_for(std::chrono::seconds(2));
  const auto after = monitor.snapshot();
  EXPECT_TRUE(alive(sim));
  EXPECT_TRUE(alive(onboard));
  EXPECT_GT(after.states - before.states, 600) << "sim states in 2 s after the fuzz";
  EXPECT_GT(after.torque_commands - before.torque_commands, 600) << "torque commands in 2 s after the fuzz";
  EXPECT_GE(after.timing - before.timing, 1) << "timing telemetry after the fuzz";

  kill(sim.pid, SIGTERM);
  const auto [sim_status, sim_json] = finish(sim, 10);
  const auto [onboard_status, onboard_json] = finish(onboard, 10);
  stop.store(true);
  listener.join();
  ASSERT_TRUE(WIFEXITED(sim_status)) << "sim killed by signal " << (WIFSIGNALED(sim_status) ? WTERMSIG(sim_status) : 0);
  ASSERT_TRUE(WIFEXITED(onboard_status)) << "onboard killed by signal "
                                         << (WIFSIGNALED(onboard_status) ? WTERMSIG(onboard_status) : 0);
  EXPECT_EQ(WEXITSTATUS(sim_status), 0);
  EXPECT_EQ(WEXITSTATUS(onboard_status), 0);
  ASSERT_FALSE(sim_json.is_discarded());
  ASSERT_FALSE(onboard_json.is_discarded());
  if (gait == "stand") {
    EXPECT_FALSE(sim_json["fell"].get<bool>()) << "the robot fell while fuzzed";
  }
  const std::int64_t cmd_rejected = sumOf(sim_json["rejected_by_reason"]);
  const std::int64_t state_rejected = sumOf(onboard_json["states_rejected_by_reason"]);
  EXPECT_GT(sim_json["rejected_by_reason"]["malformed"].get<std::int64_t>(), 100);
  EXPECT_GT(onboard_json["states_rejected_by_reason"]["malformed"].get<std::int64_t>(), 100);
  EXPECT_GT(onboard_json["states_rejected_by_reason"]["out_of_range"].get<std::int64_t>() +
                onboard_json["states_rejected_by_reason"]["non_finite"].get<std::int64_t>(),
            0);

  std::printf("fuzz (%s): seed %llu, %.1f s, %lld messages:", gait.c_str(), static_cast<unsigned long long>(seed), fuzz_s,
              static_cast<long long>(sent));
  for (const auto& [k, v] : fuzzer.counts) std::printf(" %s %lld", k.c_str(), static_cast<long long>(v));
  std::printf("\nsim rejected %lld commands %s\nonboard rejected %lld states %s\n", static_cast<long long>(cmd_rejected),
              sim_json["rejected_by_reason"].dump().c_str(), static_cast<long long>(state_rejected),
              onboard_json["states_rejected_by_reason"].dump().c_str());
  std::printf("after the fuzz (2 s): %lld states, %lld torque commands; sim watchdog trips %lld, onboard watchdog trips %lld\n",
              static_cast<long long>(after.states - before.states),
              static_cast<long long>(after.torque_commands - before.torque_commands),
              static_cast<long long>(sim_json["watchdog_trips"].get<std::int64_t>()),
              static_cast<long long>(onboard_json["watchdog_trips"].get<std::int64_t>()));
}

TEST(LcmFuzz, SimAndOnboardSurviveRandomTruncatedAndForgedPayloads) { fuzzAgainst("stand", 12.0); }

TEST(LcmFuzz, TrottingOnboardWithPerceptionSurvives) { fuzzAgainst("trot", 8.0); }
