#pragma once
// Runs stride_sil for the SIL tests and parses its report (the last JSON line of its output).

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace stride_sil_test {

struct SilRun {
  int rc = -1;
  std::string out;
  nlohmann::json report;
};

inline std::string bin() { return std::string(STRIDE_BINARY_DIR) + "/bin/stride_sil"; }
inline std::string scenario(const std::string& name) { return std::string(STRIDE_SOURCE_DIR) + "/scenarios/" + name; }

// Runs a shell command; its exit code and what it printed (stdout; stderr too if the command
// redirects it).
inline SilRun runCommand(const std::string& cmd) {
  SilRun r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  while (fgets(buf.data(), static_cast<int>(buf.size()), p)) r.out += buf.data();
  const int st = pclose(p);
  r.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

// Runs stride_sil in a private network namespace when this process may make one (root), so the
// LCM traffic stays on a loopback of its own; otherwise as is (tools/test.sh already made one).
inline SilRun sil(const std::string& args) {
  static const bool can_unshare = std::system("unshare -n true > /dev/null 2>&1") == 0;
  const std::string inner = bin() + " " + args + " 2>&1";
  const std::string cmd =
      can_unshare ? "unshare -n bash -c 'ip link set lo up; ip route add 224.0.0.0/4 dev lo; " + inner + "'" : inner;
  SilRun r = runCommand(cmd);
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

// What every walk to a goal must show: no fall, the goal reached, tracked closely, and every
// planning cycle either a new plan or a counted fallback, under 2% of them fallbacks. Planning
// cycles only: at the goal the MPC stops replanning.
inline void expectPlannedWalkToGoal(const nlohmann::json& j, int min_cycles) {
  EXPECT_FALSE(j["fell"].get<bool>()) << j["fell_reason"];
  EXPECT_TRUE(j["reached_goal"].get<bool>()) << "final base " << j["sim"]["final_base"].dump();
  EXPECT_LT(j["base_pos_rmse_m"].get<double>(), 0.03);
  EXPECT_LT(j["base_rot_rmse_deg"].get<double>(), 3.0);
  const int cycles = j["onboard"]["mpc_cycles"].get<int>();
  EXPECT_GT(cycles, min_cycles);
  EXPECT_EQ(j["replans"].get<int>() + j["fallbacks"].get<int>(), cycles);
  EXPECT_LE(j["fallbacks"].get<int>(), cycles / 50) << "under 2% of the cycles fall back to the previous plan";
}

// Executed footholds: the measured foot position in the middle of every planned stance (at
// least 5 rows, 12.5 ms, long) while a plan is in force, from a tracking CSV (stride_onboard
// --tracking-csv, stride_sil --artifacts DIR/tracking.csv).
inline std::vector<std::array<double, 3>> executedFootholds(const std::string& csv) {
  std::ifstream in(csv);
  std::string header;
  std::getline(in, header);
  std::vector<std::vector<double>> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::vector<double> v;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) v.push_back(std::atof(cell.c_str()));
    if (v.size() == 39) rows.push_back(std::move(v));
  }
  // Columns: t, 6 base ref, 6 base meas, 12 foot ref, 12 foot meas (25..36), contact_ref, plan_in_force.
  std::vector<std::array<double, 3>> out;
  for (int foot = 0; foot < 4; ++foot) {
    size_t start = 0;
    bool in_stance = false;
    for (size_t k = 0; k <= rows.size(); ++k) {
      const bool stance = k < rows.size() && rows[k][38] > 0.5 && (static_cast<int>(rows[k][37]) & (1 << foot));
      if (stance && !in_stance) start = k;
      if (!stance && in_stance && k - start >= 5) {
        const auto& m = rows[(start + k) / 2];
        out.push_back({m[25 + 3 * foot], m[26 + 3 * foot], m[27 + 3 * foot]});
      }
      in_stance = stance;
    }
  }
  return out;
}

}  // namespace stride_sil_test

using stride_sil_test::executedFootholds;
using stride_sil_test::expectPlannedWalkToGoal;
using stride_sil_test::scenario;
using stride_sil_test::sil;
using stride_sil_test::SilRun;
