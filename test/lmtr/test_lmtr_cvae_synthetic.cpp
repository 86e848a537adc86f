// The training pipeline on a synthetic two-mode dataset: C++ writes the dataset (sharded, with an
// interrupted-then-resumed run), Python trains the CVAE and exports the model, C++ decodes.
// Checks: the Eigen decoder reproduces torch's decoder, and the nearest-neighbour z recovers each
// training task's mode (which a decoder that ignored z could not: the modes are 2 apart and a
// mode-blind prediction sits halfway).

#include <stride/lmtr/dataset.hpp>
#include <stride/lmtr/decoder.hpp>
#include <stride/lmtr_tools/synthetic_task.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <unistd.h>

namespace fs = std::filesystem;
using namespace stride;
namespace syn = stride::lmtr_tools::synthetic;

namespace {

// ctest runs each test of this binary as its own process, possibly in parallel: one folder each.
const fs::path kWork = fs::path(STRIDE_BINARY_DIR) / "test_tmp" / "lmtr_cvae_synthetic" /
                       ("pid" + std::to_string(::getpid()));
const std::string kSynth = std::string(STRIDE_BINARY_DIR) + "/bin/stride_lmtr_synth";
constexpr int kTasks = 240;

int run(const std::string& cmd) {
  std::printf("+ %s\n", cmd.c_str());
  std::fflush(stdout);
  return std::system(cmd.c_str());
}

class LmtrCvaeSynthetic : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    fs::remove_all(kWork);
    fs::create_directories(kWork);
    const std::string data = (kWork / "data").string();
    // One shard alone first (as a batch scheduler would run it), then the pool does the rest.
    setup_ok_ = run(kSynth + " --out " + data + " --tasks " + std::to_string(kTasks) + " --of 4 --shard 1 --quiet") == 0 &&
                !fs::exists(kWork / "data" / "manifest.json") &&
                run(kSynth + " --out " + data + " --tasks " + std::to_string(kTasks) + " --of 4 --jobs 2") == 0;
    if (!setup_ok_) return;
    const std::string train = "/usr/bin/python3 " + std::string(STRIDE_SOURCE_DIR) +
                              "/tools/lmtr/train_cvae.py --dataset " + data + " --out " + (kWork / "m.lmtr").string() +
                              " --epochs 60 --hidden 64,64 --z-dim 4 --batch 64 --seed 0 --quiet --reference " +
                              (kWork / "ref.json").string();
    setup_ok_ = run(train) == 0;
  }
  static void TearDownTestSuite() {
    if (setup_ok_) fs::remove_all(kWork);
  }
  void SetUp() override {
    ASSERT_TRUE(setup_ok_) << "dataset generation or training failed (needs /usr/bin/python3 with torch)";
  }
  static bool setup_ok_;
};
bool LmtrCvaeSynthetic::setup_ok_ = false;

}  // namespace

TEST_F(LmtrCvaeSynthetic, DatasetIsCompleteAfterResume) {
  const lmtr::Dataset d = lmtr::readDataset((kWork / "data").string());
  EXPECT_EQ(d.records(), kTasks * syn::kRecordsPerTask);
  EXPECT_EQ(d.shards.size(), 4u);
  for (std::int64_t i = 0; i < d.records(); ++i) {
    const auto task = syn::makeTask(1, static_cast<std::int64_t>(d.meta(i, 0)));
    const auto& r = task[static_cast<std::size_t>(i % syn::kRecordsPerTask)];
    ASSERT_EQ(d.x(i, 0), r.x[0]);
    ASSERT_EQ(d.tau(i, syn::kTauDim - 1), r.tau[syn::kTauDim - 1]);
  }
}

TEST_F(LmtrCvaeSynthetic, EigenDecoderReproducesTorch) {
  auto model = std::make_shared<const lmtr::LmtrModel>(lmtr::LmtrModel::load((kWork / "m.lmtr").string()));
  EXPECT_EQ(model->kind(), "synthetic");
  lmtr::LmtrDecoder decoder(model);
  std::ifstream in(kWork / "ref.json");
  const auto ref = nlohmann::json::parse(in);
  ASSERT_GE(ref["z"].size(), 8u);
  double worst = 0.0;
  for (std::size_t i = 0; i < ref["z"].size(); ++i) {
    const auto zv = ref["z"][i].get<std::vector<double>>();
    const auto xv = ref["x"][i].get<std::vector<double>>();
    const auto tv = ref["tau"][i].get<std::vector<double>>();
    Eigen::VectorXd tau(decoder.tauDim());
    decoder.decode(Eigen::Map<const Eigen::VectorXd>(zv.data(), static_cast<Eigen::Index>(zv.size())),
                   Eigen::Map<const Eigen::VectorXd>(xv.data(), static_cast<Eigen::Index>(xv.size())), tau);
    worst = std::max(worst, (tau - Eigen::Map<const Eigen::VectorXd>(tv.data(), static_cast<Eigen::Index>(tv.size())))
                                .cwiseAbs()
                                .maxCoeff());
  }
  std::printf("max |tau_eigen - tau_torch| = %.3g\n", worst);
  EXPECT_LT(worst, 1e-6);
}

TEST_F(LmtrCvaeSynthetic, NearestNeighbourLatentRecoversTheMode) {
  auto model = std::make_shared<const lmtr::LmtrModel>(lmtr::LmtrModel::load((kWork / "m.lmtr").string()));
  lmtr::LmtrDecoder decoder(model);
  lmtr::LatentLookup lookup(model);
  const lmtr::Dataset d = lmtr::readDataset((kWork / "data").string());
  int training = 0, right = 0, right_zero_z = 0;
  double err_sum = 0.0;
  Eigen::VectorXd z(decoder.zDim()), tau(decoder.tauDim()), other(decoder.tauDim());
  for (std::int64_t i = 0; i < d.records(); ++i) {
    const Eigen::VectorXd x = d.x.row(i).transpose();
    const auto r = lookup.lookup(x, z);
    if (r.nearest_distance != 0.0) continue;  // a held-out (validation) record
    ++training;
    const int mode = static_cast<int>(d.meta(i, 1));
    syn::tauFor(x.data(), -mode, other.data());
    const Eigen::VectorXd truth = d.tau.row(i).transpose();
    decoder.decode(z, x, tau);
    err_sum += (tau - truth).norm();
    right += (tau - truth).norm() < (tau - other).norm() ? 1 : 0;
    decoder.decode(Eigen::VectorXd::Zero(decoder.zDim()), x, tau);
    right_zero_z += (tau - truth).norm() < (tau - other).norm() ? 1 : 0;
  }
  ASSERT_GT(training, kTasks * syn::kRecordsPerTask / 2);
  const double accuracy = static_cast<double>(right) / training;
  std::printf("training records %d: mode right with look-up z %.3f (with z = 0: %.3f), mean |tau err| %.3f "
              "(mode separation %.1f)\n",
              training, accuracy, static_cast<double>(right_zero_z) / training, err_sum / training,
              2.0 * syn::kModeOffset);
  EXPECT_GT(accuracy, 0.95);
  EXPECT_LT(err_sum / training, 0.5 * syn::kModeOffset);
}
