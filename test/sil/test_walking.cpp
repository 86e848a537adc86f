// Walking through stride_sil: the MPC (heuristic initializer) plans online in one process, the
// whole-body controller tracks, the simulator in the other, lockstep over LCM. A trot to a goal
// 3 m ahead takes about a minute of wall time here (the MPC runs at 0.2-0.3 x real time).
#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <map>
#include <string>

namespace {

struct SilRun {
  int rc = -1;
  std::string out;
  nlohmann::json report;
};

std::string bin() { return std::string(STRIDE_BINARY_DIR) + "/bin/stride_sil"; }
std::string scenario(const std::string& name) { return std::string(STRIDE_SOURCE_DIR) + "/scenarios/" + name; }

// Runs stride_sil in a private network namespace when this process may make one (root), so the
// LCM traffic stays on a loopback of its own; otherwise as is (tools/test.sh already made one).
SilRun sil(const std::string& args) {
  static const bool can_unshare = std::system("unshare -n true > /dev/null 2>&1") == 0;
  const std::string inner = bin() + " " + args + " 2>&1";
  const std::string cmd =
      can_unshare ? "unshare -n bash -c 'ip link set lo up; ip route add 224.0.0.0/4 dev lo; " + inner + "'" : inner;
  SilRun r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  while (fgets(buf.data(), static_cast<int>(buf.size()), p)) r.out += buf.data();
  const int st = pclose(p);
  r.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  // The report is the last line that starts with '{'.
  size_t start = r.out.rfind("\n{");
  start = start == std::string::npos ? (r.out.rfind('{', 0) == 0 ? 0 : std::string::npos) : start + 1;
  if (start != std::string::npos) {
    try {
      r.report = nlohmann::json::parse(r.out.substr(start));
    } catch (...) {
    }
  }
  return r;
}

}  // namespace

TEST(Walking, TrotReachesAGoalThreeMetresAheadWithoutFalling) {
  const SilRun r = sil("--scenario " + scenario("flat_goal_3m.yaml") + " --gait trot --no-depth");
  ASSERT_EQ(r.rc, 0) << r.out;
  const auto& j = r.report;
  std::printf("trot 3 m: reached %d fell %d distance %.2f m mean %.2f max %.2f m/s, rmse %.1f mm %.2f deg, cycles %d "
              "replans %d fallbacks %d, solve p50 %.0f ms, rtf %.2f\n",
              j["reached_goal"].get<bool>(), j["fell"].get<bool>(), j["distance_m"].get<double>(),
              j["mean_speed_mps"].get<double>(), j["max_speed_mps"].get<double>(), 1000 * j["base_pos_rmse_m"].get<double>(),
              j["base_rot_rmse_deg"].get<double>(), j["onboard"]["mpc_cycles"].get<int>(), j["replans"].get<int>(),
              j["fallbacks"].get<int>(), j["solve_ms"]["p50"].get<double>(), j["real_time_factor"].get<double>());
  EXPECT_TRUE(j["mpc_active"].get<bool>());
  EXPECT_FALSE(j["fell"].get<bool>()) << j["fell_reason"];
  EXPECT_TRUE(j["reached_goal"].get<bool>()) << "final base " << j["sim"]["final_base"].dump();
  EXPECT_GT(j["distance_m"].get<double>(), 2.8);
  EXPECT_LT(j["base_pos_rmse_m"].get<double>(), 0.03);
  EXPECT_LT(j["base_rot_rmse_deg"].get<double>(), 3.0);
  const int cycles = j["onboard"]["mpc_cycles"].get<int>();
  EXPECT_GT(cycles, 100);
  EXPECT_EQ(j["replans"].get<int>() + j["fallbacks"].get<int>(), cycles);
  EXPECT_LT(j["fallbacks"].get<int>(), cycles / 2) << "most cycles hand over a plan";
}

TEST(Walking, LockstepTrotIsDeterministic) {
  const std::string args = "--scenario " + scenario("flat_goal_3m.yaml") + " --gait trot --no-depth --duration 3.5";
  const SilRun a = sil(args), b = sil(args);
  ASSERT_EQ(a.rc, 0) << a.out;
  ASSERT_EQ(b.rc, 0) << b.out;
  EXPECT_GT(a.report["replans"].get<int>(), 5) << "the runs must have walked";
  EXPECT_GT(a.report["distance_m"].get<double>(), 0.1);
  EXPECT_EQ(a.report["trajectory_digest"], b.report["trajectory_digest"]);
  EXPECT_EQ(a.report["command_digest"], b.report["command_digest"]);
  EXPECT_EQ(a.report["replans"], b.report["replans"]);
}
