// HeightMapTerrain: derivatives against central differences, planes reproduced, steps rounded.
#include <stride/elevation/height_map_terrain.hpp>

#include <gtest/gtest.h>

#include <random>

using namespace stride::elevation;

namespace {
std::shared_ptr<const TerrainSnapshot> snapshotOf(double (*f)(double, double)) {
  ElevationMap map(GridSpec{2.0, 2.0, 0.02}, FusionParams{});
  std::vector<Eigen::Vector3f> pts;
  for (int r = 0; r < map.rows(); ++r)
    for (int c = 0; c < map.cols(); ++c) {
      const double x = map.originX() + c * map.resolution(), y = map.originY() + r * map.resolution();
      pts.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(f(x, y)));
    }
  map.fuse(pts, Eigen::Vector3d(0, 0, 2), 0.0);
  TerrainProcessor proc;
  return proc.process(map, 0, 0, 0, 0);
}
double plane(double x, double y) { return 0.05 + 0.1 * x - 0.2 * y; }
double bumps(double x, double y) { return 0.05 * std::sin(3 * x) * std::cos(2 * y) + (x > 0.3 ? 0.1 : 0.0); }
}  // namespace

TEST(HeightMapTerrain, ReproducesPlanesInside) {
  HeightMapTerrain t(snapshotOf(plane));
  for (double x = -0.8; x < 0.8; x += 0.037)
    for (double y = -0.8; y < 0.8; y += 0.041) {
      EXPECT_NEAR(t.height(x, y), plane(x, y), 1e-6);
      EXPECT_NEAR(t.heightGradient(x, y).x(), 0.1, 1e-5);
      EXPECT_NEAR(t.heightGradient(x, y).y(), -0.2, 1e-5);
    }
}

TEST(HeightMapTerrain, DerivativesMatchCentralDifferences) {
  HeightMapTerrain t(snapshotOf(bumps));
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-0.9, 0.9);
  const double h = 1e-6;
  double worst_g = 0, worst_h = 0, worst_c = 0;
  for (int k = 0; k < 500; ++k) {
    const double x = u(rng), y = u(rng);
    const Eigen::Vector2d g = t.heightGradient(x, y);
    const Eigen::Vector2d g_fd((t.height(x + h, y) - t.height(x - h, y)) / (2 * h), (t.height(x, y + h) - t.height(x, y - h)) / (2 * h));
    worst_g = std::max(worst_g, (g - g_fd).norm() / std::max(1.0, g.norm()));
    const Eigen::Matrix2d H = t.heightHessian(x, y);
    Eigen::Matrix2d H_fd;
    H_fd.col(0) = (t.heightGradient(x + h, y) - t.heightGradient(x - h, y)) / (2 * h);
    H_fd.col(1) = (t.heightGradient(x, y + h) - t.heightGradient(x, y - h)) / (2 * h);
    worst_h = std::max(worst_h, (H - H_fd).norm() / std::max(1.0, H.norm()));
    const Eigen::Vector2d cg = t.footholdCostGradient(x, y);
    const Eigen::Vector2d cg_fd((t.footholdCost(x + h, y) - t.footholdCost(x - h, y)) / (2 * h),
                                (t.footholdCost(x, y + h) - t.footholdCost(x, y - h)) / (2 * h));
    worst_c = std::max(worst_c, (cg - cg_fd).norm() / std::max(1.0, cg.norm()));
  }
  EXPECT_LT(worst_g, 1e-6);
  EXPECT_LT(worst_h, 1e-5);
  EXPECT_LT(worst_c, 1e-6);
}

TEST(HeightMapTerrain, StepIsRoundedOverTwoCellsAndCostPeaksAtIt) {
  HeightMapTerrain t(snapshotOf(bumps), 0.05);
  // Beyond two cells from the step (x = 0.3) the height is the surface's, plus the offset.
  EXPECT_NEAR(t.height(0.36, 0.0), bumps(0.36, 0.0) + 0.05, 2e-3);
  EXPECT_NEAR(t.height(0.24, 0.0), bumps(0.24, 0.0) + 0.05, 2e-3);
  EXPECT_GT(t.footholdCost(0.3, 0.0), 5.0 * t.footholdCost(0.6, 0.0));
  EXPECT_NE(t.describe().find("offset"), std::string::npos);
}

// The clearance grid (ProcessParams::clearance_radius_m): the filled map widened, so a swing
// sample 4 cm before a 0.1 m step already sees its top; without it, the height itself.
TEST(HeightMapTerrain, ClearanceIsTheMapWidenedByTheRadius) {
  ElevationMap map(GridSpec{2.0, 2.0, 0.02}, FusionParams{});
  std::vector<Eigen::Vector3f> pts;
  for (int r = 0; r < map.rows(); ++r)
    for (int c = 0; c < map.cols(); ++c) {
      const double x = map.originX() + c * map.resolution(), y = map.originY() + r * map.resolution();
      pts.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(x > 0.3 ? 0.1 : 0.0));
    }
  map.fuse(pts, Eigen::Vector3d(0, 0, 2), 0.0);
  ProcessParams pp;
  pp.clearance_radius_m = 0.04;
  TerrainProcessor with(pp), without;
  const HeightMapTerrain t(with.process(map, 0, 0, 0, 0)), plain(without.process(map, 0, 0, 0, 0));
  EXPECT_NEAR(plain.clearanceSample(0.2, 0.0, 0.04).height, plain.height(0.2, 0.0), 1e-12);
  EXPECT_NEAR(t.height(0.2, 0.0), 0.0, 2e-3);
  EXPECT_NEAR(t.clearanceSample(0.2, 0.0, 0.04).height, 0.0, 2e-3) << "10 cm before the step: ground";
  EXPECT_NEAR(t.clearanceSample(0.28, 0.0, 0.04).height, 0.1, 2e-3) << "2 cm before the step: its top";
  // 4 cm before it, the widened grid's last high cell: the B-spline gives 5/6 of the step there.
  EXPECT_GT(t.clearanceSample(0.26, 0.0, 0.04).height, 0.08);
  EXPECT_LT(t.height(0.26, 0.0), 0.02);
  // The widened grid is a B-spline too: its derivatives match central differences.
  const double h = 1e-6;
  for (double x = 0.1; x < 0.4; x += 0.013) {
    const stride::terrain::HeightSample s = t.clearanceSample(x, 0.01, 0.04);
    const double fd = (t.clearanceSample(x + h, 0.01, 0.04).height - t.clearanceSample(x - h, 0.01, 0.04).height) / (2 * h);
    EXPECT_NEAR(s.gradient.x(), fd, 1e-6 * std::max(1.0, std::abs(fd)));
  }
}
