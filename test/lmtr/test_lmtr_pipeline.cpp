// The whole LMTR pipeline on a small scale: expert generation (a pool of shard processes),
// segmentation into {x, tau}, CVAE training with python3-torch, and decoding onboard: the Eigen
// decoder reproduces torch, and the LMTR guess of a training task is closer to feasible
// than the naive guess and refines to convergence.

#include <stride/init/naive_guess.hpp>
#include <stride/lmtr/dataset.hpp>
#include <stride/lmtr/initializer.hpp>
#include <stride/lmtr_tools/expert.hpp>
#include <stride/planner/robot_model.hpp>
#include <stride/planner/solver.hpp>
#include <stride/robot/robot_description.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>

namespace fs = std::filesystem;
using namespace stride;

namespace {
int run(const std::string& cmd) {
  std::printf("+ %s\n", cmd.c_str());
  std::fflush(stdout);
  return std::system(cmd.c_str());
}
}  // namespace

TEST(LmtrPipeline, GenerateSegmentTrainDecodeRefine) {
  const fs::path work = fs::path(STRIDE_BINARY_DIR) / "test_tmp" / "lmtr_pipeline";
  fs::remove_all(work);
  fs::create_directories(work);
  const std::string data = (work / "data").string(), model_path = (work / "flat.lmtr").string();
  constexpr int kTasks = 16, kSegments = 3;
  ASSERT_EQ(run(std::string(STRIDE_BINARY_DIR) + "/bin/stride_lmtr_gen --kind flat --out " + data + " --tasks " +
                std::to_string(kTasks) + " --segments " + std::to_string(kSegments) +
                " --seed 7 --max-iter 200 --of 4 --jobs 2"),
            0);
  const lmtr::Dataset d = lmtr::readDataset(data);
  EXPECT_EQ(d.spec.kind, "flat");
  EXPECT_EQ(d.spec.xDim(), 27);
  EXPECT_EQ(d.spec.tauDim(), lmtr::kTauDim);
  EXPECT_GE(d.records(), kTasks * kSegments / 2) << "most expert chains should converge";
  ASSERT_EQ(run("/usr/bin/python3 " + std::string(STRIDE_SOURCE_DIR) + "/tools/lmtr/train_cvae.py --dataset " + data +
                " --out " + model_path + " --epochs 150 --hidden 128,128 --batch 16 --val-fraction 0 --seed 0 --quiet" +
                " --reference " + (work / "ref.json").string()),
            0);

  auto model = std::make_shared<const lmtr::LmtrModel>(lmtr::LmtrModel::load(model_path));
  EXPECT_EQ(model->kind(), "flat");
  EXPECT_EQ(model->numPairs(), d.records());
  {  // Eigen decoder = torch decoder.
    lmtr::LmtrDecoder decoder(model);
    std::ifstream in(work / "ref.json");
    const auto ref = nlohmann::json::parse(in);
    double worst = 0.0;
    for (std::size_t i = 0; i < ref["z"].size(); ++i) {
      const auto zv = ref["z"][i].get<std::vector<double>>(), xv = ref["x"][i].get<std::vector<double>>(),
                 tv = ref["tau"][i].get<std::vector<double>>();
      Eigen::VectorXd tau(lmtr::kTauDim);
      decoder.decode(Eigen::Map<const Eigen::VectorXd>(zv.data(), static_cast<Eigen::Index>(zv.size())),
                     Eigen::Map<const Eigen::VectorXd>(xv.data(), static_cast<Eigen::Index>(xv.size())), tau);
      worst = std::max(worst, (tau - Eigen::Map<const Eigen::VectorXd>(tv.data(), lmtr::kTauDim)).cwiseAbs().maxCoeff());
    }
    EXPECT_LT(worst, 1e-6);
  }

  // Onboard on the first segment of training task 0 (the same SH task the generator sampled).
  const planner::PlannerModel pm =
      planner::makePlannerModel(robot::RobotDescription::fromUrdfFile(robot::RobotDescription::defaultUrdfPath()));
  const planner::PlannerParams params;
  lmtr_tools::ExpertOptions eo;
  eo.seed = 7;
  lmtr::LmtrInitializer lmtr_init(model, lmtr::TaskKind::kFlat);
  int better = 0, converged = 0, checked = 0;
  for (int t = 0; t < 3; ++t) {
    const lmtr_tools::ShTask sh = lmtr_tools::sampleShTask(eo, t);
    const lmtr_tools::ExpertSegment seg = lmtr_tools::segmentTask(sh, lmtr_tools::initialTask(pm, sh), 0.0, eo, params);
    const planner::Task task = lmtr_init.prepare({seg.task, seg.gamma, seg.features});
    if (lmtr_init.lookupResult().nearest_distance > 1e-9) continue;  // that chain did not converge: not in the data
    ++checked;
    planner::TrajectoryProblem problem(pm, params, task);
    const std::vector<double> x_lmtr = lmtr_init.guess(problem), x_naive = init::naiveGuess(problem);
    const double v_lmtr = problem.maxViolation(x_lmtr.data()), v_naive = problem.maxViolation(x_naive.data());
    std::printf("task %d: max violation of the LMTR guess %.3g, of the naive guess %.3g\n", t, v_lmtr, v_naive);
    better += v_lmtr < 0.75 * v_naive ? 1 : 0;
    planner::SolverOptions so;
    so.max_iterations = 150;
    const auto r = planner::solve(problem, x_lmtr, so);
    std::printf("task %d: refined from LMTR in %d iterations (%s)\n", t, r.stats.iterations, r.stats.status.c_str());
    converged += r.stats.converged ? 1 : 0;
  }
  ASSERT_GE(checked, 2);
  EXPECT_EQ(better, checked);
  EXPECT_EQ(converged, checked);

  // Decoder (look-up + decode) time.
  Eigen::VectorXd x = lmtr_init.x();
  std::vector<double> ms;
  for (int i = 0; i < 300; ++i) {
    x[2] = 0.001 * i;
    const auto t0 = std::chrono::steady_clock::now();
    lmtr_init.decodeX(x);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::nth_element(ms.begin(), ms.begin() + 150, ms.end());
  std::printf("decode median %.4f ms\n", ms[150]);
  EXPECT_LT(ms[150], 1.0);
}
