// stride_audit on a log written here with known timing: the figures it reports are the ones put in.
#include <stride_lcm/channels.hpp>
#include <stride_lcm/robot_state_t.hpp>
#include <stride_lcm/timing_samples_t.hpp>

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>

namespace fs = std::filesystem;

namespace {

std::string run(const std::string& cmd, int* exit_code) {
  std::string out;
  FILE* p = popen(cmd.c_str(), "r");
  char buf[4096];
  while (size_t n = fread(buf, 1, sizeof(buf), p)) out.append(buf, n);
  const int st = pclose(p);
  *exit_code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return out;
}

template <typename Msg>
void writeEvent(lcm::LogFile* log, int64_t t_us, const std::string& channel, const Msg& m) {
  std::vector<uint8_t> buf(static_cast<size_t>(m.getEncodedSize()));
  m.encode(buf.data(), 0, static_cast<int>(buf.size()));
  lcm::LogEvent ev;
  ev.eventnum = 0;
  ev.timestamp = t_us;
  ev.channel = channel;
  ev.datalen = static_cast<int32_t>(buf.size());
  ev.data = buf.data();
  log->writeEvent(&ev);
}

// 4000 WBC ticks at 2.5 ms: lateness 0.01 ms except every 100th at 0.2 ms; three consecutive
// misses at ticks 1000-1002; 400 samples per batch. States 0..99 with seq 50 and 51 missing.
fs::path writeLog(int misses) {
  const fs::path path = fs::path(STRIDE_BINARY_DIR) / ("audit_test_" + std::to_string(misses) + ".lcmlog");
  fs::remove(path);
  lcm::LogFile log(path.string(), "w");
  for (int b = 0; b < 10; ++b) {
    stride_lcm::timing_samples_t m;
    m.thread_name = "wbc";
    m.period_ms = 2.5;
    m.first_tick = 400 * b;
    m.dropped_total = 0;
    m.n = 400;
    for (int i = 0; i < 400; ++i) {
      const int tick = 400 * b + i;
      const double late = (tick % 100 == 0) ? 0.2 : 0.01;
      m.release_ms.push_back(2.5 * tick + late);
      m.lateness_ms.push_back(late);
      m.exec_ms.push_back(0.1);
      m.missed.push_back(tick >= 1000 && tick < 1000 + misses ? 1 : 0);
      m.skipped.push_back(0);
      m.plan_age_ms.push_back(NAN);
    }
    writeEvent(&log, 1000000LL * b, stride_lcm::channels::kTimingSamples, m);
  }
  for (int s = 0; s < 100; ++s) {
    if (s == 50 || s == 51) continue;
    stride_lcm::robot_state_t st{};
    st.seq = s;
    writeEvent(&log, 2500LL * s, stride_lcm::channels::kState, st);
  }
  return path;
}

}  // namespace

TEST(StrideAudit, ReportsWhatTheLogHolds) {
  const fs::path log = writeLog(3);
  const fs::path out = fs::path(STRIDE_BINARY_DIR) / "audit_test_out";
  int code = -1;
  const std::string stdout_text =
      run(std::string(STRIDE_AUDIT_BIN) + " --log " + log.string() + " --out-dir " + out.string() + " --threshold wbc.miss_rate=0.01", &code);
  ASSERT_EQ(code, 0) << stdout_text;
  const auto j = nlohmann::json::parse(stdout_text);
  const auto& w = j["threads"]["wbc"];
  EXPECT_EQ(w["ticks"], 4000);
  EXPECT_EQ(w["deadline_misses"], 3);
  EXPECT_EQ(w["longest_miss_run"], 3);
  EXPECT_NEAR(w["miss_rate"].get<double>(), 3.0 / 4000, 1e-12);
  EXPECT_NEAR(w["release_jitter_ms"]["p50"].get<double>(), 0.01, 1e-12);
  EXPECT_NEAR(w["release_jitter_ms"]["p99"].get<double>(), 0.01, 1e-12);   // 1% of ticks at 0.2: rank 3960 is still 0.01
  EXPECT_NEAR(w["release_jitter_ms"]["p999"].get<double>(), 0.2, 1e-12);
  EXPECT_NEAR(w["release_jitter_ms"]["max"].get<double>(), 0.2, 1e-12);
  EXPECT_NEAR(w["period_ms"]["p50"].get<double>(), 2.5, 1e-9);
  EXPECT_EQ(j["lcm"]["state"]["gaps"], 1);
  EXPECT_EQ(j["lcm"]["state"]["missing"], 2);
  EXPECT_TRUE(j["pass"].get<bool>());
  EXPECT_TRUE(fs::exists(out / "timing_wbc.png"));
  EXPECT_TRUE(fs::exists(out / "audit.json"));
}

TEST(StrideAudit, FailsAThresholdAndNamesIt) {
  const fs::path log = writeLog(20);
  int code = -1;
  const std::string text = run(std::string(STRIDE_AUDIT_BIN) + " --log " + log.string(), &code);  // default wbc.miss_rate=0.001
  EXPECT_EQ(code, 1) << text;
  const auto j = nlohmann::json::parse(text);
  EXPECT_FALSE(j["pass"].get<bool>());
  EXPECT_EQ(j["rules"][0]["metric"], "wbc.miss_rate");
  EXPECT_FALSE(j["rules"][0]["pass"].get<bool>());
}

TEST(StrideAudit, BadInputIsAClearError) {
  int code = -1;
  std::string text = run(std::string(STRIDE_AUDIT_BIN) + " --log /nonexistent.lcmlog 2>&1", &code);
  EXPECT_EQ(code, 2);
  EXPECT_NE(text.find("does not exist"), std::string::npos) << text;
  text = run(std::string(STRIDE_AUDIT_BIN) + " --frobnicate 2>&1", &code);
  EXPECT_EQ(code, 2);
  EXPECT_NE(text.find("unknown option '--frobnicate'"), std::string::npos) << text;
  const fs::path log = writeLog(0);
  text = run(std::string(STRIDE_AUDIT_BIN) + " --log " + log.string() + " --threshold mpc.miss_rate=0.1", &code);
  EXPECT_EQ(code, 1) << "a threshold on a thread that was not measured fails";
  EXPECT_NE(text.find("not measured"), std::string::npos) << text;
}
