// stride_bench lmtr's Fig. 7 case on one held-out cycle: the JSON says what it measured and holds
// per-iteration curves of both guesses on the same problem; a seed the model was trained on is
// refused (the tasks would not be held out).
#include <stride/lmtr/crc32.hpp>
#include <stride/lmtr_tools/lmtr_bench.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

namespace {

struct Captured {
  int code = 0;
  std::string out;
};

Captured runBench(const std::vector<std::string>& args) {
  std::ostringstream out;
  std::streambuf* old = std::cout.rdbuf(out.rdbuf());
  Captured c;
  c.code = stride::lmtr_tools::runLmtrBench(args);
  std::cout.rdbuf(old);
  c.out = out.str();
  return c;
}

const std::string kModel = std::string(STRIDE_SOURCE_DIR) + "/models/lmtr_flat_v1.lmtr";

}  // namespace

TEST(LmtrBench, Fig7JsonDescribesOneHeldOutCycleOfBothGuesses) {
  const Captured c = runBench({"--model", kModel, "--tasks", "1", "--cycles", "1", "--max-iter", "8", "--decoder-runs",
                               "5", "--exact-hessian", "--warm-start-mu", "1e-4", "--c2", "--json"});
  ASSERT_EQ(c.code, 0) << c.out;
  const nlohmann::json all = nlohmann::json::parse(c.out);
  const nlohmann::json& fig7 = all["cases"][1];
  EXPECT_EQ(fig7["name"], "lmtr_fig7");
  EXPECT_EQ(fig7["chain"], "expert");
  EXPECT_EQ(fig7["runs"], 1);
  EXPECT_EQ(fig7["expert_segments"], 1);
  EXPECT_NE(fig7["measured"].get<std::string>().find("held-out"), std::string::npos);
  EXPECT_EQ(fig7["solver"]["hessian"], "exact");
  EXPECT_TRUE(fig7["solver"]["lmtr_guess_c2"].get<bool>());
  EXPECT_EQ(fig7["training_seeds"], nlohmann::json::array({3}));
  {
    std::ifstream in(kModel, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    ASSERT_GT(bytes.size(), 4u);
    // The checksum the file stores in its last four bytes (little-endian), which differs between files.
    std::uint32_t stored = 0;
    for (int b = 3; b >= 0; --b) stored = (stored << 8) | static_cast<unsigned char>(bytes[bytes.size() - 4 + b]);
    char crc[9];
    std::snprintf(crc, sizeof crc, "%08x", static_cast<unsigned>(stored));
    EXPECT_NE(std::string(crc), "2144df1c") << "CRC-32's residue, the same for every valid file";
    EXPECT_EQ(stride::lmtr::crc32(bytes.data(), bytes.size() - 4), stored);
    for (const nlohmann::json* bench_case : {&fig7, &all["cases"][0]}) {
      EXPECT_EQ((*bench_case)["model"]["file"], kModel);
      EXPECT_EQ((*bench_case)["model"]["bytes"], bytes.size());
      EXPECT_EQ((*bench_case)["model"]["crc32"], crc) << "the JSON names the model file it measured";
    }
  }
  for (const char* k : {"lmtr", "heuristic", "heuristic_plain"}) {
    const nlohmann::json& g = fig7[k];
    ASSERT_EQ(g["mean_inf_pr"].size(), 9u) << k;
    ASSERT_EQ(g["mean_cost"].size(), 9u) << k;
    ASSERT_EQ(g["iterations_to_acceptable"].size(), 1u) << k;
    EXPECT_GT(g["mean_inf_pr"][0].get<double>(), 0.0) << k << ": a decoded or interpolated guess is not exactly feasible";
  }
  // The same problem for all three: the same cost function, so the guesses' costs differ only by
  // their variables; the decoded guess starts nearer to feasible than the interpolated one.
  EXPECT_LT(fig7["lmtr"]["mean_inf_pr"][0].get<double>(), fig7["heuristic"]["mean_inf_pr"][0].get<double>());
}

TEST(LmtrBench, ATrainingSeedIsRefused) {
  const Captured c = runBench({"--model", kModel, "--seed", "3", "--tasks", "1", "--cycles", "1", "--json"});
  EXPECT_EQ(c.code, 1);
  EXPECT_TRUE(c.out.empty()) << "nothing is measured: " << c.out;
}

// --candidates K: of the K nearest pairs' z the one whose post-processed guess violates least is
// kept, so the refined guess starts no less feasible than with the nearest pair's z alone.
TEST(LmtrBench, CandidateSelectionKeepsTheLeastViolatingDecode) {
  const std::vector<std::string> base{"--model", kModel, "--tasks", "1", "--cycles", "1", "--max-iter", "2", "--decoder-runs",
                                      "5", "--exact-hessian", "--warm-start-mu", "1e-4", "--c2", "--force-fit", "--json"};
  std::vector<std::string> with = base;
  with.insert(with.end(), {"--candidates", "6", "--select", "max"});
  const Captured one = runBench(base), six = runBench(with);
  ASSERT_EQ(one.code, 0) << one.out;
  ASSERT_EQ(six.code, 0) << six.out;
  const nlohmann::json a = nlohmann::json::parse(one.out)["cases"][1], b = nlohmann::json::parse(six.out)["cases"][1];
  EXPECT_EQ(a["solver"]["lmtr_candidates"], 1);
  EXPECT_EQ(b["solver"]["lmtr_candidates"], 6);
  EXPECT_EQ(a["lmtr_candidate_not_nearest"], 0);
  const int other = b["lmtr_candidate_not_nearest"];
  EXPECT_TRUE(other == 0 || other == 1) << other;
  // Iteration 0's own violation is the guess's (Ipopt only pushes it 1e-6 into its bounds).
  const double v1 = a["lmtr"]["iterations_to_acceptable_violation"]["median_curve"][0];
  const double v6 = b["lmtr"]["iterations_to_acceptable_violation"]["median_curve"][0];
  EXPECT_LE(v6, v1 + 1e-6) << "the nearest pair's z is one of the six candidates";
  if (other == 0) {
    EXPECT_NEAR(v6, v1, 1e-9) << "the same z gives the same guess";
  } else {
    EXPECT_LT(v6, v1);
  }
}

TEST(LmtrBench, BadCandidateOptionsAreRefused) {
  EXPECT_EQ(runBench({"--model", kModel, "--candidates", "0", "--json"}).code, 2);
  EXPECT_EQ(runBench({"--model", kModel, "--select", "mean", "--json"}).code, 2);
  EXPECT_EQ(runBench({"--model", kModel, "--candidates", "4", "--oracle-z", "--json"}).code, 2);
  EXPECT_EQ(runBench({"--model", kModel, "--cost-hessian", "--json"}).code, 2);
  EXPECT_EQ(runBench({"--model", kModel, "--oracle-blend", "2", "--json"}).code, 2);
  EXPECT_EQ(runBench({"--model", kModel, "--oracle-blend", "0.5", "--oracle-z", "--json"}).code, 2);
  EXPECT_EQ(runBench({"--model", kModel, "--oracle-blend", "0.5", "--chain", "lmtr", "--json"}).code, 2);
  EXPECT_EQ(runBench({"--model", kModel, "--final-state", "all", "--json"}).code, 2);
}

// --oracle-blend 0 refines the cycle's expert segment itself: feasible from the start.
TEST(LmtrBench, OracleBlendZeroStartsFromTheExpertsPlan) {
  const Captured c = runBench({"--model", kModel, "--tasks", "1", "--cycles", "1", "--max-iter", "3", "--decoder-runs", "5",
                               "--exact-hessian", "--warm-start-mu", "1e-4", "--c2", "--force-fit", "--oracle-blend", "0",
                               "--json"});
  ASSERT_EQ(c.code, 0) << c.out;
  const nlohmann::json fig7 = nlohmann::json::parse(c.out)["cases"][1];
  EXPECT_EQ(fig7["oracle_blend"], 0.0);
  EXPECT_EQ(fig7["lmtr"]["iterations_to_acceptable_violation"]["iterations"][0], 0);
  EXPECT_GT(fig7["heuristic"]["iterations_to_acceptable_violation"]["median_curve"][0].get<double>(), 1e-3);
}

// With the whole final state pinned (--final-state full) the expert's segment meets its own goal:
// still feasible from the start.
TEST(LmtrBench, OracleBlendZeroMeetsItsOwnPinnedFinalState) {
  const Captured c = runBench({"--model", kModel, "--tasks", "1", "--cycles", "2", "--max-iter", "3", "--decoder-runs", "5",
                               "--exact-hessian", "--warm-start-mu", "1e-4", "--c2", "--force-fit", "--oracle-blend", "0",
                               "--final-state", "full", "--json"});
  ASSERT_EQ(c.code, 0) << c.out;
  const nlohmann::json fig7 = nlohmann::json::parse(c.out)["cases"][1];
  EXPECT_EQ(fig7["solver"]["final_state"].get<std::string>().rfind("full", 0), 0u) << fig7["solver"]["final_state"];
  EXPECT_EQ(fig7["lmtr"]["iterations_to_acceptable_violation"]["iterations"][0], 0);
  EXPECT_EQ(fig7["lmtr"]["iterations_to_acceptable_violation"]["iterations"][1], 0);
}

// at_most_half is decided on the unscaled violation; the JSON gives a task-resampled interval of
// that ratio (with two tasks it spans the two tasks' own ratios, so it holds the pooled one).
TEST(LmtrBench, RatioIntervalResamplesTasks) {
  const Captured c = runBench({"--model", kModel, "--tasks", "2", "--cycles", "1", "--max-iter", "4", "--decoder-runs",
                               "5", "--exact-hessian", "--warm-start-mu", "1e-4", "--c2", "--force-fit", "--json"});
  ASSERT_EQ(c.code, 0) << c.out;
  const nlohmann::json fig7 = nlohmann::json::parse(c.out)["cases"][1];
  ASSERT_EQ(fig7["runs"], 2);
  const double ratio = fig7["violation_ratio_of_censored_means"];
  const double lo = fig7["ratio_interval_95"]["unscaled_violation"][0], hi = fig7["ratio_interval_95"]["unscaled_violation"][1];
  EXPECT_GE(lo, 0.0);
  EXPECT_LE(lo, ratio + 1e-12);
  EXPECT_GE(hi, ratio - 1e-12);
  EXPECT_EQ(fig7["at_most_half"].get<bool>(), ratio <= 0.5);
  EXPECT_NE(fig7["at_most_half_by"].get<std::string>().find("violation_ratio_of_censored_means"), std::string::npos);
  ASSERT_EQ(fig7["lmtr"]["iterations_to_acceptable_violation"]["mean_curve"].size(), 5u);
}

// --fresh-kkt-analysis: a cycle's counts depend on its task only, not on the solves that ran
// before it in the process. (Without it, task 101's third cycle of seed 1000 needs 3 iterations
// alone and never gets there after task 100: the KKT solver's process-wide order cache.)
TEST(LmtrBench, FreshKktAnalysisMakesACycleIndependentOfEarlierSolves) {
  const std::vector<std::string> common{"--model", kModel, "--cycles", "3", "--max-iter", "60", "--decoder-runs", "5",
                                        "--exact-hessian", "--warm-start-mu", "1e-4", "--c2", "--force-fit",
                                        "--force-ridge", "1", "--fresh-kkt-analysis", "--json"};
  std::vector<std::string> after = common, alone = common;
  after.insert(after.end(), {"--first-task", "100", "--tasks", "2"});
  alone.insert(alone.end(), {"--first-task", "101", "--tasks", "1"});
  const Captured a = runBench(after), b = runBench(alone);
  ASSERT_EQ(a.code, 0) << a.out;
  ASSERT_EQ(b.code, 0) << b.out;
  const nlohmann::json fa = nlohmann::json::parse(a.out)["cases"][1], fb = nlohmann::json::parse(b.out)["cases"][1];
  EXPECT_TRUE(fb["solver"]["fresh_kkt_analysis"].get<bool>());
  const int runs_b = fb["runs"];
  ASSERT_GT(runs_b, 0);
  ASSERT_GT(fa["runs"].get<int>(), runs_b);
  const int offset = fa["runs"].get<int>() - runs_b;  // task 100's cycles come first
  for (const char* guess : {"lmtr", "heuristic"}) {
    const auto& va = fa[guess]["iterations_to_acceptable_violation"]["iterations"];
    const auto& vb = fb[guess]["iterations_to_acceptable_violation"]["iterations"];
    const auto& sa = fa[guess]["iterations_to_acceptable"];
    const auto& sb = fb[guess]["iterations_to_acceptable"];
    for (int k = 0; k < runs_b; ++k) {
      EXPECT_EQ(va[offset + k], vb[k]) << guess << " cycle " << k << " (unscaled)";
      EXPECT_EQ(sa[offset + k], sb[k]) << guess << " cycle " << k << " (scaled)";
    }
  }
}
