// The models shipped in models/ load as what they claim to be, decode a real task into a
// guess of the planner's size, and decode (look-up + MLP) in well under the 1 ms budget.

#include <stride/lmtr/initializer.hpp>
#include <stride/planner/robot_model.hpp>
#include <stride/robot/robot_description.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>

using namespace stride;

namespace {

void checkShipped(const std::string& file, lmtr::TaskKind kind) {
  const std::string path = std::string(STRIDE_SOURCE_DIR) + "/models/" + file;
  auto init = lmtr::LmtrInitializer::fromFile(path, kind);
  EXPECT_EQ(init->model().kind(), lmtr::taskKindName(kind));
  const planner::PlannerModel pm =
      planner::makePlannerModel(robot::RobotDescription::fromUrdfFile(robot::RobotDescription::defaultUrdfPath()));
  planner::Task task = planner::standingTask(pm, std::make_shared<terrain::FlatTerrain>(0.0), 0.0, 0.1, 0.2);
  task.horizon = 1.2;
  std::vector<lmtr::TerrainFeature> edges;
  if (kind == lmtr::TaskKind::kTerrain) edges.push_back({0.7, 0.0, 0.1, 0.0});
  const planner::Task prepared = init->prepare({task, lmtr::Pose2{0.6, 0.0, 0.0}, edges});
  EXPECT_GT(prepared.goal.x, task.start.position.x()) << "the decoded segment should move forward";
  planner::TrajectoryProblem problem(pm, planner::PlannerParams{}, prepared);
  const std::vector<double> x0 = init->guess(problem);
  ASSERT_EQ(static_cast<int>(x0.size()), problem.numVariables());
  for (double v : x0) ASSERT_TRUE(std::isfinite(v));
  Eigen::VectorXd x = init->x();
  std::vector<double> ms;
  for (int i = 0; i < 200; ++i) {
    x[2] = 0.002 * i;
    const auto t0 = std::chrono::steady_clock::now();
    init->decodeX(x);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::nth_element(ms.begin(), ms.begin() + 100, ms.end());
  std::printf("%s: %d expert pairs, decode median %.4f ms\n", file.c_str(), init->model().numPairs(), ms[100]);
  EXPECT_LT(ms[100], 1.0);
}

}  // namespace

TEST(LmtrShippedModels, FlatModelLoadsAndDecodes) { checkShipped("lmtr_flat_v1.lmtr", lmtr::TaskKind::kFlat); }
// v2: the pipeline on 16x the data (11520 expert pairs, models/README.md session 14); the runtime's flat model since session 15.
TEST(LmtrShippedModels, FlatV2ModelLoadsAndDecodes) { checkShipped("lmtr_flat_v2.lmtr", lmtr::TaskKind::kFlat); }
// v3: experts solved with the exact Hessian (5386 pairs, models/README.md session 16): the Fig. 7 model.
TEST(LmtrShippedModels, FlatV3ModelLoadsAndDecodes) { checkShipped("lmtr_flat_v3.lmtr", lmtr::TaskKind::kFlat); }
TEST(LmtrShippedModels, TerrainModelLoadsAndDecodes) { checkShipped("lmtr_terrain_v1.lmtr", lmtr::TaskKind::kTerrain); }
TEST(LmtrShippedModels, AFlatModelIsRefusedForTerrainTasks) {
  EXPECT_THROW(lmtr::LmtrInitializer::fromFile(std::string(STRIDE_SOURCE_DIR) + "/models/lmtr_flat_v1.lmtr",
                                               lmtr::TaskKind::kTerrain),
               lmtr::ModelError);
}

// prepareWithZ (the bench's --oracle-z): the looked-up z gives prepare()'s segment; another
// pair's z decodes another one; a z of the wrong size or with NaN is refused.
TEST(LmtrShippedModels, PrepareWithZDecodesTheGivenLatent) {
  auto init = lmtr::LmtrInitializer::fromFile(std::string(STRIDE_SOURCE_DIR) + "/models/lmtr_flat_v1.lmtr",
                                              lmtr::TaskKind::kFlat);
  const planner::PlannerModel pm =
      planner::makePlannerModel(robot::RobotDescription::fromUrdfFile(robot::RobotDescription::defaultUrdfPath()));
  planner::Task task = planner::standingTask(pm, std::make_shared<terrain::FlatTerrain>(0.0), 0.0, 0.1, 0.2);
  task.horizon = 1.2;
  const lmtr::InitializerInput in{task, lmtr::Pose2{0.6, 0.0, 0.0}, {}};
  const planner::Task looked_up = init->prepare(in);
  const Eigen::VectorXd z = init->z(), tau = init->tau();
  const planner::Task same = init->prepareWithZ(in, z);
  EXPECT_LT((init->tau() - tau).norm(), 1e-12);
  EXPECT_DOUBLE_EQ(same.goal.x, looked_up.goal.x);
  const int other = init->lookupResult().nearest == 0 ? 1 : 0;
  init->prepareWithZ(in, init->model().pairs_z.row(other).transpose());
  EXPECT_GT((init->tau() - tau).norm(), 1e-6);
  EXPECT_LT((init->z() - init->model().pairs_z.row(other).transpose()).norm(), 1e-15);
  EXPECT_THROW(init->prepareWithZ(in, Eigen::VectorXd::Zero(z.size() + 1)), std::invalid_argument);
  Eigen::VectorXd bad = z;
  bad[0] = std::nan("");
  EXPECT_THROW(init->prepareWithZ(in, bad), std::invalid_argument);
}
