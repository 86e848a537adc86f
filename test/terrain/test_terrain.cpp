// Analytic terrains: height, gradient, Hessian and foothold cost gradient against finite
// differences; box geometry; bad boxes rejected.
#include <stride/terrain/terrain.hpp>

#include <gtest/gtest.h>

#include <random>

using namespace stride::terrain;

TEST(Terrain, FlatIsFlat) {
  FlatTerrain t(0.2);
  EXPECT_EQ(t.height(3, -1), 0.2);
  EXPECT_EQ(t.heightGradient(3, -1).norm(), 0.0);
  EXPECT_NEAR((t.normal(1, 2) - Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-15);
}

TEST(Terrain, BoxDerivativesMatchFiniteDifferences) {
  Box b;
  b.center = {1.0, 0.2, 0.05};
  b.size = {0.8, 1.0, 0.1};
  b.yaw = 0.3;
  BoxTerrain t(0.0, {b});
  EXPECT_NEAR(t.height(1.0, 0.2), 0.1, 1e-12);
  EXPECT_NEAR(t.height(-1.0, 0.2), 0.0, 1e-12);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(0.4, 1.6);
  const double h = 1e-6;
  int near_edge = 0;
  for (int k = 0; k < 400; ++k) {
    const double x = u(rng), y = u(rng) - 0.8;
    const Eigen::Vector2d g = t.heightGradient(x, y);
    const Eigen::Vector2d fd((t.height(x + h, y) - t.height(x - h, y)) / (2 * h),
                             (t.height(x, y + h) - t.height(x, y - h)) / (2 * h));
    EXPECT_LE((g - fd).norm(), 1e-5 * std::max(1.0, fd.norm()));
    const Eigen::Matrix2d H = t.heightHessian(x, y);
    Eigen::Matrix2d Hfd;
    Hfd.col(0) = (t.heightGradient(x + h, y) - t.heightGradient(x - h, y)) / (2 * h);
    Hfd.col(1) = (t.heightGradient(x, y + h) - t.heightGradient(x, y - h)) / (2 * h);
    EXPECT_LE((H - Hfd).norm(), 1e-3 * std::max(1.0, Hfd.norm()));
    const Eigen::Vector2d cg = t.footholdCostGradient(x, y);
    const Eigen::Vector2d cfd((t.footholdCost(x + h, y) - t.footholdCost(x - h, y)) / (2 * h),
                              (t.footholdCost(x, y + h) - t.footholdCost(x, y - h)) / (2 * h));
    EXPECT_LE((cg - cfd).norm(), 1e-4 * std::max(1.0, cfd.norm()));
    if (g.norm() > 0.1) ++near_edge;
  }
  EXPECT_GT(near_edge, 5);  // the samples did visit the smoothed edges
  EXPECT_GT(t.footholdCost(0.6 + 0.4 * std::cos(0.3) - 0.4 * std::cos(0.3), 0.2), -1.0);
}

TEST(Terrain, RejectsBadBoxes) {
  Box b;
  b.size = {1, -1, 1};
  EXPECT_THROW(BoxTerrain(0.0, {b}), std::invalid_argument);
  b.size = {1, 1, 1};
  b.center.x() = std::nan("");
  EXPECT_THROW(BoxTerrain(0.0, {b}), std::invalid_argument);
}
