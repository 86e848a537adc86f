// HAL conformance of stride_sim, checked by stride_hal_check (tools/hal_check) through the LCM
// contract alone: it passes in lockstep and in real time, and a simulator broken on purpose by a
// --debug-* switch fails the rule that names what it broke. (A driver author runs the same tool
// against a driver: docs/hal_check.md.)
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <string>

namespace {

const std::string kBin = std::string(STRIDE_BINARY_DIR) + "/bin/";
const std::string kScenario = std::string(STRIDE_SOURCE_DIR) + "/scenarios/stand.yaml";

std::string freshUrl() {
  static int counter = 0;
  const int port = 20000 + static_cast<int>((getpid() * 17 + ++counter * 211 + 7) % 30000);
  return "udpm://239.255.76.67:" + std::to_string(port) + "?ttl=0";
}

struct Check {
  int rc = -1;
  nlohmann::json report;
  std::string out;
  bool failed(const std::string& rule) const {
    for (const auto& f : report["failed"])
      if (f == rule) return true;
    return false;
  }
  std::string status(const std::string& rule) const {
    for (const auto& r : report["rules"])
      if (r["name"] == rule) return r["status"];
    return "missing";
  }
};

// Runs stride_hal_check against a stride_sim it starts with these arguments.
Check runCheck(const std::string& sim_args, const std::string& check_args) {
  const std::string peer = kBin + "stride_sim --scenario " + kScenario + " --duration 60 " + sim_args;
  const std::string cmd = kBin + "stride_hal_check --lcm-url '" + freshUrl() + "' --peer '" + peer + "' " + check_args;
  Check c;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return c;
  std::array<char, 4096> buf{};
  while (fgets(buf.data(), buf.size(), p)) c.out += buf.data();
  const int st = pclose(p);
  c.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  const auto nl = c.out.find_last_of('\n', c.out.size() >= 2 ? c.out.size() - 2 : 0);
  const std::string last = nl == std::string::npos ? c.out : c.out.substr(nl + 1);
  c.report = nlohmann::json::parse(last, nullptr, false);
  return c;
}

}  // namespace

TEST(HalConformance, SimPassesInLockstep) {
  const Check c = runCheck("--lockstep-timeout-s 0.3", "--lockstep-watchdog-s 0.3");
  ASSERT_FALSE(c.report.is_discarded()) << c.out;
  EXPECT_EQ(c.rc, 0) << c.report["failed"].dump();
  EXPECT_EQ(c.report["mode"], "lockstep");
  for (const char* rule : {"lockstep.advances_on_command", "command.applied", "command.nan_rejected", "command.inf_rejected",
                           "command.torque_limit_rejected", "command.negative_gain_rejected",
                           "command.out_of_order_rejected", "command.wrong_state_seq_rejected", "command.damping_mode",
                           "watchdog.damps_when_commands_stop", "state.well_formed", "state.utime_step", "channels.depth"})
    EXPECT_EQ(c.status(rule), "pass") << rule;
}

// Only the wall-clock rules can fail because a shared CI machine was busy: those get one retry.
// command.pd_law counts too: a checker scheduled late shows the peer's watchdog in some states
// (CI once measured 94.5% of the states within the law against the rule's 95%).
bool onlyTimingFailed(const Check& c) {
  if (c.report.is_discarded() || c.report["failed"].empty()) return false;
  for (const auto& f : c.report["failed"]) {
    const std::string name = f;
    if (name.rfind("timing.", 0) != 0 && name != "state.seq_gaps" && name != "command.pd_law") return false;
  }
  return true;
}

TEST(HalConformance, SimPassesInRealTime) {
  Check c = runCheck("--mode realtime", "");
  if (onlyTimingFailed(c)) {
    std::printf("timing rules failed on a busy machine (%s), retrying once\n", c.report["failed"].dump().c_str());
    c = runCheck("--mode realtime", "");
  }
  ASSERT_FALSE(c.report.is_discarded()) << c.out;
  EXPECT_EQ(c.rc, 0) << c.report["failed"].dump() << "\n" << c.report["rules"].dump();
  EXPECT_EQ(c.report["mode"], "realtime");
  for (const char* rule : {"timing.state_rate", "timing.real_time_factor", "state.seq_gaps", "command.pd_law",
                           "command.applied", "command.nan_rejected", "command.torque_limit_rejected",
                           "watchdog.damps_when_commands_stop", "watchdog.recovers", "channels.depth"})
    EXPECT_EQ(c.status(rule), "pass") << rule;
}

TEST(HalConformance, NoWatchdogFailsTheWatchdogRule) {
  const Check c = runCheck("--lockstep-timeout-s 0.3 --debug-disable-watchdog", "--lockstep-watchdog-s 0.3");
  ASSERT_FALSE(c.report.is_discarded()) << c.out;
  EXPECT_EQ(c.rc, 1);
  EXPECT_TRUE(c.failed("watchdog.damps_when_commands_stop")) << c.report["failed"].dump();
  EXPECT_FALSE(c.failed("command.nan_rejected"));
}

TEST(HalConformance, FrozenSequenceNumbersFailTheSeqRule) {
  const Check c = runCheck("--mode realtime --debug-freeze-seq", "--mode realtime");
  ASSERT_FALSE(c.report.is_discarded()) << c.out;
  EXPECT_EQ(c.rc, 1);
  EXPECT_TRUE(c.failed("state.seq_increasing")) << c.report["failed"].dump();
}

TEST(HalConformance, UncheckedCommandsFailTheRejectionRules) {
  const Check c = runCheck("--debug-accept-any-command", "");
  ASSERT_FALSE(c.report.is_discarded()) << c.out;
  EXPECT_EQ(c.rc, 1);
  EXPECT_EQ(c.report["mode"], "lockstep");
  EXPECT_TRUE(c.failed("command.nan_rejected")) << c.report["failed"].dump();
  EXPECT_TRUE(c.failed("command.torque_limit_rejected"));
  EXPECT_TRUE(c.failed("command.negative_gain_rejected"));
  EXPECT_FALSE(c.failed("command.out_of_order_rejected"));  // the seq checks stay on
}
