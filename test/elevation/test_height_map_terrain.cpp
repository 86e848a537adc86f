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
