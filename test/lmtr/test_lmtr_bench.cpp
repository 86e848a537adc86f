// stride_bench lmtr's Fig. 7 case on one held-out cycle: the JSON says what it measured and holds
// per-iteration curves of both guesses on the same problem; a seed the model was trained on is
// refused (the tasks would not be held out).
#include <stride/lmtr_tools/lmtr_bench.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <iostream>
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
