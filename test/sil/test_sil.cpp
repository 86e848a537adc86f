// Scenario runs through stride_sil: standing, a scripted sway, a push, determinism, faults, and
// the command line's errors. Each run is a few seconds of wall time.
#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>
#include <stride_lcm/joint_command_t.hpp>
#include <stride_lcm/robot_state_t.hpp>
#include <stride_lcm/timing_stats_t.hpp>

#include <gtest/gtest.h>

#include <chrono>

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <string>
#include <thread>

#include "sil_run.hpp"

TEST(Sil, StandsTenSecondsOnTheReference) {
  const SilRun r = sil("--scenario " + scenario("stand.yaml"));
  ASSERT_EQ(r.rc, 0) << r.out;
  const auto& j = r.report;
  EXPECT_EQ(j["scenario"], "stand");
  EXPECT_EQ(j["gait"], "stand");
  EXPECT_DOUBLE_EQ(j["sim_time_s"].get<double>(), 10.0);
  EXPECT_FALSE(j["fell"].get<bool>());
  EXPECT_TRUE(j["reached_goal"].get<bool>());
  EXPECT_LT(j["base_pos_max_err_m"].get<double>(), 0.005);
  EXPECT_LT(j["base_rot_max_err_deg"].get<double>(), 1.0);
  EXPECT_EQ(j["wbc_failed_solves"].get<int>(), 0);
  EXPECT_EQ(j["watchdog_trips"].get<int>(), 0);
  for (const char* k : {"scenario", "gait", "sim_time_s", "wall_time_s", "real_time_factor", "reached_goal", "fell",
                        "distance_m", "mean_speed_mps", "max_speed_mps", "base_pos_rmse_m", "base_rot_rmse_deg",
                        "replans", "failed_solves", "fallbacks", "solve_ms", "iterations", "wbc_ms",
                        "deadline_misses", "trajectory_digest"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_GT(j["real_time_factor"].get<double>(), 1.0);
  std::printf("stand: pos max err %.3g m, rot max err %.3g deg, wbc p99 %.3f ms, rtf %.2f\n",
              j["base_pos_max_err_m"].get<double>(), j["base_rot_max_err_deg"].get<double>(),
              j["wbc_ms"]["p99"].get<double>(), j["real_time_factor"].get<double>());
}

TEST(Sil, StandsUpFromACrouch) {
  const SilRun r = sil("--scenario " + scenario("stand.yaml") + " --initial crouch --duration 4");
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_FALSE(r.report["fell"].get<bool>());
  EXPECT_LT(r.report["base_pos_max_err_m"].get<double>(), 0.005);
  // The sim's final base height is the nominal one, not the crouch's 0.30 m.
  EXPECT_GT(r.report["sim"]["final_base"]["z"].get<double>(), 0.45);
}

TEST(Sil, TracksTheScriptedSway) {
  const SilRun r = sil("--scenario " + scenario("stand_sway.yaml") + " --duration 8");
  ASSERT_EQ(r.rc, 0) << r.out;
  const auto& j = r.report;
  EXPECT_FALSE(j["fell"].get<bool>());
  EXPECT_LT(j["base_pos_rmse_m"].get<double>(), 0.005);
  EXPECT_LT(j["base_rot_rmse_deg"].get<double>(), 1.0);
  std::printf("sway: pos rmse %.3g m, rot rmse %.3g deg\n", j["base_pos_rmse_m"].get<double>(),
              j["base_rot_rmse_deg"].get<double>());
}

TEST(Sil, AbsorbsALateralPush) {
  // 100 N lateral for 0.2 s at 4 s (and 80 N forward at 7 s), with sensor noise.
  const SilRun r = sil("--scenario " + scenario("stand_push.yaml"));
  ASSERT_EQ(r.rc, 0) << r.out;
  const auto& j = r.report;
  EXPECT_EQ(j["pushes"].get<int>(), 2);
  EXPECT_FALSE(j["fell"].get<bool>());
  EXPECT_TRUE(j["reached_goal"].get<bool>());
  EXPECT_LT(j["base_pos_max_err_m"].get<double>(), 0.05);
  std::printf("push: pos max err %.3g m, rmse %.3g m\n", j["base_pos_max_err_m"].get<double>(),
              j["base_pos_rmse_m"].get<double>());
}

TEST(Sil, TwoLockstepRunsGiveTheSameTrajectory) {
  const std::string args = "--scenario " + scenario("stand_push.yaml") + " --duration 5";
  const SilRun a = sil(args), b = sil(args);
  ASSERT_EQ(a.rc, 0) << a.out;
  ASSERT_EQ(b.rc, 0) << b.out;
  EXPECT_EQ(a.report["trajectory_digest"], b.report["trajectory_digest"]);
  EXPECT_EQ(a.report["command_digest"], b.report["command_digest"]);
  EXPECT_EQ(a.report["pushes"].get<int>(), 1);
  // A different noise seed is a different trajectory: the digest is not a constant.
  const SilRun c = sil(args + " --seed 99");
  ASSERT_EQ(c.rc, 0) << c.out;
  EXPECT_NE(a.report["trajectory_digest"], c.report["trajectory_digest"]);
}

TEST(Sil, StoppedCommandsLeaveTheRobotDamped) {
  const SilRun r = sil("--scenario " + scenario("stand.yaml") + " --duration 4 --stop-commands-at 1.5");
  ASSERT_EQ(r.rc, 0) << r.out;
  const auto& j = r.report;
  // Every tick after the stop ran on the sim's damping (its watchdog). Before the stop the sim
  // waits only 5 ms per tick in this run, so a tick slowed by a loaded machine may trip too.
  const int trips = j["watchdog_trips"].get<int>();
  EXPECT_GE(trips, 1000);
  EXPECT_LE(trips, 1000 + 30);
  EXPECT_EQ(j["damping_ticks"].get<int>(), trips);
  EXPECT_EQ(j["sim"]["commands_accepted"].get<int>() + trips, 1600);
  // Damped, not flailing: the joints have come to rest in the last second.
  EXPECT_LT(j["max_joint_speed_last_s"].get<double>(), 0.5);
  std::printf("stop: watchdog trips %d, max joint speed in the last second %.3g rad/s, fell %d\n",
              j["watchdog_trips"].get<int>(), j["max_joint_speed_last_s"].get<double>(), j["fell"].get<bool>());
}

TEST(Sil, MalformedAndOutOfOrderMessagesAreRejectedAndCounted) {
  const std::string args = "--scenario " + scenario("stand.yaml") + " --duration 3";
  const SilRun clean = sil(args);
  const SilRun r = sil(args + " --inject-faults");
  ASSERT_EQ(clean.rc, 0) << clean.out;
  ASSERT_EQ(r.rc, 0) << r.out;
  const auto& j = r.report;
  const auto& inj = j["injected"];
  const auto& st = j["states_rejected_by_reason"];
  const auto& cm = j["commands_rejected_by_reason"];
  ASSERT_GT(inj["states"]["malformed"].get<int>(), 5);
  EXPECT_EQ(st["malformed"], inj["states"]["malformed"]);
  EXPECT_EQ(st["non_finite"], inj["states"]["non_finite"]);
  // State 0 resent during the lockstep handshake reaches the runtime as a duplicate when the
  // runtime heard an earlier copy: up to handshake_resends more.
  const int injected_dup = inj["states"]["out_of_order"].get<int>() + inj["states"]["duplicate_or_out_of_order"].get<int>();
  const int rejected_dup = st["duplicate"].get<int>() + st["out_of_order"].get<int>();
  EXPECT_GE(rejected_dup, injected_dup);
  EXPECT_LE(rejected_dup, injected_dup + j["sim"].value("handshake_resends", 0));
  // A NaN command that arrives after the sim moved on is rejected for its state seq instead.
  EXPECT_EQ(cm["non_finite"].get<int>() + cm["wrong_state_seq"].get<int>(),
            inj["commands"]["non_finite"].get<int>() + inj["commands"]["wrong_state_seq"].get<int>());
  // Under load every NaN command can arrive late (CI once counted all as wrong_state_seq); the
  // simulator's non-finite check itself is tested in test_sim_lockstep.
  EXPECT_GT(cm["non_finite"].get<int>() + cm["wrong_state_seq"].get<int>(), 0);
  // Rejected messages change nothing: the executed trajectory is the clean run's.
  EXPECT_EQ(j["trajectory_digest"], clean.report["trajectory_digest"]);
  EXPECT_FALSE(j["fell"].get<bool>());
}

TEST(Sil, RecordsTheRunWithTimingTelemetry) {
  const std::string log = std::string(STRIDE_BINARY_DIR) + "/sil_test_log_" + std::to_string(getpid()) + ".lcm";
  std::remove(log.c_str());
  const SilRun r = sil("--scenario " + scenario("stand.yaml") + " --duration 2.5 --no-depth --log " + log);
  ASSERT_EQ(r.rc, 0) << r.out;
  lcm::LogFile f(log, "r");
  ASSERT_TRUE(f.good());
  std::map<std::string, int> count;
  std::set<std::int64_t> state_seqs, command_seqs;
  int wbc_windows = 0;
  while (const lcm::LogEvent* e = f.readNextEvent()) {
    ++count[e->channel];
    if (e->channel == "STRIDE_STATE") {
      stride_lcm::robot_state_t m;
      ASSERT_GE(m.decode(e->data, 0, e->datalen), 0);
      state_seqs.insert(m.seq);
    } else if (e->channel == "STRIDE_COMMAND") {
      stride_lcm::joint_command_t m;
      ASSERT_GE(m.decode(e->data, 0, e->datalen), 0);
      command_seqs.insert(m.seq);
    } else if (e->channel == "STRIDE_TIMING") {
      stride_lcm::timing_stats_t m;
      ASSERT_GE(m.decode(e->data, 0, e->datalen), 0);
      if (m.thread_name == "wbc") {
        ++wbc_windows;
        EXPECT_DOUBLE_EQ(m.period_ms, 2.5);
        EXPECT_GT(m.ticks, 0);
        EXPECT_GE(m.exec_max_ms, m.exec_p50_ms);
      }
    }
  }
  // Nothing lost: every state the sim sent (seq 0-1000) and every command (seq 1-1001). lcm-logger
  // (a 30-message queue) recorded 893 of the 1001 states in CI; stride_record's queue is unbounded.
  const std::int64_t ticks = r.report["sim"]["ticks"].get<std::int64_t>();
  EXPECT_EQ(ticks, 1000);
  EXPECT_EQ(static_cast<std::int64_t>(state_seqs.size()), ticks + 1);
  EXPECT_EQ(*state_seqs.begin(), 0);
  EXPECT_EQ(*state_seqs.rbegin(), ticks);
  EXPECT_EQ(static_cast<std::int64_t>(command_seqs.size()), r.report["onboard"]["commands_sent"].get<std::int64_t>());
  EXPECT_GE(static_cast<std::int64_t>(command_seqs.size()), ticks);
  EXPECT_EQ(*command_seqs.rbegin() - *command_seqs.begin() + 1, static_cast<std::int64_t>(command_seqs.size()));
  EXPECT_GE(wbc_windows, 2);  // one per second of sim time, and the final one
  EXPECT_GE(count["STRIDE_TIMING_SAMPLES"], 2);
  // The recorder's own count is the file's.
  const auto& rec = r.report["log_recording"];
  ASSERT_TRUE(rec.is_object()) << r.report.dump();
  int events = 0;
  for (const auto& [ch, n] : count) {
    events += n;
    EXPECT_EQ(rec["by_channel"][ch]["events"].get<int>(), n) << ch;
  }
  EXPECT_EQ(rec["events"].get<int>(), events);
  EXPECT_FALSE(rec["write_failed"].get<bool>());
  std::remove(log.c_str());
}

TEST(Sil, RecorderCommandLineErrorsAreClear) {
  auto run = [](const std::string& args) {
    return stride_sil_test::runCommand(std::string(STRIDE_BINARY_DIR) + "/bin/stride_record " + args + " 2>&1");
  };
  SilRun r = run("");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.out.find("--out PATH is required"), std::string::npos) << r.out;
  r = run("--out x.lcm --bogus");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.out.find("unknown option '--bogus'"), std::string::npos) << r.out;
  r = run("--out x.lcm --rt-priority 120");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.out.find("--rt-priority"), std::string::npos) << r.out;
  const std::string existing = std::string(STRIDE_BINARY_DIR) + "/recorder_existing_" + std::to_string(getpid()) + ".lcm";
  std::ofstream(existing) << "keep";
  r = run("--out " + existing);
  EXPECT_EQ(r.rc, 6);
  EXPECT_NE(r.out.find("exists (use --force"), std::string::npos) << r.out;
  std::ifstream kept(existing);
  std::string content;
  kept >> content;
  EXPECT_EQ(content, "keep");  // not overwritten
  std::remove(existing.c_str());
  r = run("--out /nonexistent_dir/x.lcm");
  EXPECT_EQ(r.rc, 6);
  EXPECT_NE(r.out.find("cannot write /nonexistent_dir/x.lcm"), std::string::npos) << r.out;
}

TEST(Sil, RealTimeModeStands) {
  // Both processes on the steady clock (no lockstep): slower than lockstep (wall = sim time),
  // kept short. Tracking is looser than in lockstep because of the unsynchronized phases.
  // With two CPUs or more the WBC gets the last one to itself: the onboard's other threads (LCM's
  // receive threads included) are kept off it, and its summary lists any that are not.
  const int ncpu = static_cast<int>(std::thread::hardware_concurrency());
  const std::string wbc_cpu = ncpu >= 2 ? " --wbc-cpu " + std::to_string(ncpu - 1) : "";
  const SilRun r = sil("--scenario " + scenario("stand_sway.yaml") + " --realtime --duration 4 --no-depth" + wbc_cpu);
  ASSERT_EQ(r.rc, 0) << r.out;
  const auto& j = r.report;
  EXPECT_EQ(j["mode"], "realtime");
  if (ncpu >= 2) {
    const auto& setup = j["onboard"]["realtime_setup"];
    EXPECT_EQ(setup["wbc_cpu"], ncpu - 1) << setup.dump();
    if (setup["wbc_sched_fifo"].get<bool>()) {  // pinning is permitted wherever SCHED_FIFO is
      EXPECT_TRUE(setup["wbc_cpu_exclusive"].get<bool>()) << setup.dump();
      EXPECT_TRUE(setup["threads_sharing_wbc_cpu"].empty()) << "expected no other onboard thread on the WBC's CPU, got "
                                                            << setup["threads_sharing_wbc_cpu"].dump();
    }
  }
  EXPECT_FALSE(j["fell"].get<bool>());
  EXPECT_LT(j["base_pos_rmse_m"].get<double>(), 0.02);
  EXPECT_GT(j["sim"]["commands_accepted"].get<int>(), 1400);
  std::printf("realtime: pos rmse %.3g m, watchdog trips %d, onboard stale ticks %d\n",
              j["base_pos_rmse_m"].get<double>(), j["watchdog_trips"].get<int>(), j["onboard"]["stale_ticks"].get<int>());
}

TEST(Sil, CommandLineErrorsAreClear) {
  SilRun r = sil("--scenario " + scenario("stand.yaml") + " --bogus 1");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.out.find("unknown option '--bogus'"), std::string::npos) << r.out;
  r = sil("--scenario /nonexistent/x.yaml");
  EXPECT_EQ(r.rc, 3);
  EXPECT_NE(r.out.find("/nonexistent/x.yaml"), std::string::npos) << r.out;
  const std::string bad = std::string(STRIDE_BINARY_DIR) + "/bad_scenario_for_sil.yaml";
  std::ofstream(bad) << "name: x\nduration_s: 1\nspeed_of_light: 3\n";
  r = sil("--scenario " + bad);
  EXPECT_EQ(r.rc, 3);
  EXPECT_NE(r.out.find("speed_of_light"), std::string::npos) << r.out;
  r = sil("--scenario " + scenario("stand.yaml") + " --gait hop");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.out.find("--gait"), std::string::npos) << r.out;
  r = sil("");
  EXPECT_EQ(r.rc, 2);
  r = sil("--scenario " + scenario("stand.yaml") + " --duration -1");
  EXPECT_EQ(r.rc, 2);
  r = sil("--scenario " + scenario("stand.yaml") + " --max-speed 0");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.out.find("--max-speed"), std::string::npos) << r.out;
  // The onboard refuses a missing model and the run ends at once: before, the lockstep sim waited
  // out the 600 s wall limit for commands that were never coming.
  const auto t0 = std::chrono::steady_clock::now();
  r = sil("--scenario " + scenario("flat_lmtr_4m.yaml") + " --gait lmtr --no-depth --duration 1 --lmtr-model /nonexistent/m.lmtr");
  EXPECT_NE(r.rc, 0);
  EXPECT_NE(r.out.find("LMTR model file '/nonexistent/m.lmtr' cannot be opened"), std::string::npos) << r.out;
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 60.0)
      << "stride_sil should stop the simulator when the onboard fails";
}
