// The stand part of the SIL fault matrix (issue #8): stride_sil runs stride_sim and
// stride_onboard --gait stand in lockstep with a scenario's faults block or a push, and the robot
// must not fall; the report counts what was injected (the sim's faults counters) and what the
// runtime saw and did (seq gaps, tracking error). The walking cases need the MPC and live with it.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <string>

namespace {

const std::string kBin = std::string(STRIDE_BINARY_DIR) + "/bin/";

nlohmann::json runStand(const std::string& extra_yaml) {
  static int counter = 0;
  const std::string path =
      ::testing::TempDir() + "stand_fault_" + std::to_string(getpid()) + "_" + std::to_string(++counter) + ".yaml";
  std::ofstream(path) << "name: stand_fault\nduration_s: 5\ngait: stand\nnoise: {seed: 2}\n" << extra_yaml << "\n";
  const std::string cmd = kBin + "stride_sil --scenario " + path + " --no-depth 2>/dev/null";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 8192> buf{};
  while (p && fgets(buf.data(), buf.size(), p)) out += buf.data();
  if (p) pclose(p);
  const auto nl = out.find_last_of('\n', out.size() >= 2 ? out.size() - 2 : 0);
  return nlohmann::json::parse(nl == std::string::npos ? out : out.substr(nl + 1), nullptr, false);
}

void report(const char* name, const nlohmann::json& j) {
  const auto& f = j["sim"]["faults"];
  std::printf("%s: fell %d, base error rmse %.4f max %.4f m; injected: states dropped %lld of %lld, commands delayed %lld "
              "(%d ticks), pushes %d; runtime: seq gaps %lld, watchdog trips %lld\n",
              name, j["fell"].get<bool>(), j["base_pos_rmse_m"].get<double>(), j["onboard"]["base_pos_max_err_m"].get<double>(),
              f["states_dropped"].get<long long>(), f["states_total"].get<long long>(),
              f["commands_delayed"].get<long long>(), f["command_delay_ticks"].get<int>(),
              j["sim"]["pushes_applied"].get<int>(), j["onboard"]["seq_gaps"].get<long long>(),
              j["onboard"]["watchdog_trips"].get<long long>());
}

}  // namespace

TEST(StandFaultMatrix, FivePercentStateDrops) {
  const auto j = runStand("faults: {state_drop: 0.05}");
  ASSERT_FALSE(j.is_discarded());
  report("5% state drops", j);
  EXPECT_FALSE(j["fell"].get<bool>());
  const long long dropped = j["sim"]["faults"]["states_dropped"];
  EXPECT_GT(dropped, 50);
  EXPECT_LT(dropped, 150);
  // The runtime saw each dropped state as a gap in the sequence (the last state may be one).
  EXPECT_NEAR(j["onboard"]["seq_gaps"].get<double>(), static_cast<double>(dropped), 1.0);
  EXPECT_EQ(j["sim"]["watchdog_trips"], 0);
  EXPECT_LT(j["onboard"]["base_pos_max_err_m"].get<double>(), 0.02);
}

TEST(StandFaultMatrix, TwentyMillisecondCommandDelay) {
  const auto j = runStand("faults: {command_delay_ms: 20}");
  ASSERT_FALSE(j.is_discarded());
  report("20 ms command delay", j);
  EXPECT_FALSE(j["fell"].get<bool>());
  EXPECT_EQ(j["sim"]["faults"]["command_delay_ticks"], 8);
  EXPECT_GT(j["sim"]["faults"]["commands_delayed"].get<int>(), 1900);
  EXPECT_LT(j["onboard"]["base_pos_max_err_m"].get<double>(), 0.02);
}

TEST(StandFaultMatrix, PushOf150NewtonsFor0_2Seconds) {
  const auto j = runStand("pushes: [{at_s: 2.5, force_n: [0, 150, 0], duration_s: 0.2}]");
  ASSERT_FALSE(j.is_discarded());
  report("150 N push", j);
  EXPECT_FALSE(j["fell"].get<bool>());
  EXPECT_EQ(j["sim"]["pushes_applied"], 1);
  EXPECT_GT(j["onboard"]["base_pos_max_err_m"].get<double>(), 0.005) << "the push moved the base";
  EXPECT_LT(j["onboard"]["base_pos_max_err_m"].get<double>(), 0.1);
}

TEST(StandFaultMatrix, DropsDelayAndPushTogether) {
  const auto j = runStand(
      "faults: {state_drop: 0.05, command_delay_ms: 20}\npushes: [{at_s: 2.5, force_n: [150, 0, 0], duration_s: 0.2}]");
  ASSERT_FALSE(j.is_discarded());
  report("drops + delay + push", j);
  EXPECT_FALSE(j["fell"].get<bool>());
  EXPECT_GT(j["sim"]["faults"]["states_dropped"].get<int>(), 50);
  EXPECT_GT(j["sim"]["faults"]["commands_delayed"].get<int>(), 1500);
  EXPECT_EQ(j["sim"]["pushes_applied"], 1);
}
