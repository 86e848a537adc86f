// Elevation mapping on a synthetic scene: depth rays cast against a known step, fused into the
// map; accuracy on measured cells, hole filling, slope cost and the step's edge feature.
#include <stride/elevation/elevation_map.hpp>
#include <stride/elevation/terrain_processor.hpp>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace stride::elevation;

namespace {

constexpr double kPi = 3.14159265358979323846;

// Ground z = 0 with a step of `rise` beyond a line through (edge_x, 0) yawed by edge_yaw.
struct StepScene {
  double edge_x = 1.2, edge_yaw = 10.0 * kPi / 180.0, rise = 0.20;
  double signedDistance(double x, double y) const {  // along the step normal
    return (x - edge_x) * std::cos(edge_yaw) + y * std::sin(edge_yaw);
  }
  double height(double x, double y) const { return signedDistance(x, y) > 0.0 ? rise : 0.0; }
};

// A RealSense-like depth sensor: rays over a field of view, marched against the scene.
std::vector<Eigen::Vector3f> castDepth(const StepScene& scene, const Eigen::Vector3d& origin, double yaw, double pitch_down,
                                       std::mt19937_64* rng, double noise_sigma) {
  std::vector<Eigen::Vector3f> pts;
  std::normal_distribution<double> noise(0.0, noise_sigma);
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(pitch_down, Eigen::Vector3d::UnitY())).toRotationMatrix();
  const int W = 96, H = 64;
  const double hfov = 87.0 * kPi / 180.0, vfov = 58.0 * kPi / 180.0;
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      const double az = hfov * (u / (W - 1.0) - 0.5), el = vfov * (v / (H - 1.0) - 0.5);
      const Eigen::Vector3d d = (R * Eigen::Vector3d(1.0, std::tan(az), std::tan(el))).normalized();
      double t = 0.0, prev = 0.0;
      bool hit = false;
      for (t = 0.01; t < 6.0; t += 0.005) {
        const Eigen::Vector3d p = origin + t * d;
        if (p.z() <= scene.height(p.x(), p.y())) {
          hit = true;
          break;
        }
        prev = t;
      }
      if (!hit) continue;
      double lo = prev, hi = t;  // bisection on the surface crossing (a vertical face or the top)
      for (int k = 0; k < 40; ++k) {
        const double mid = 0.5 * (lo + hi);
        const Eigen::Vector3d p = origin + mid * d;
        (p.z() <= scene.height(p.x(), p.y()) ? hi : lo) = mid;
      }
      const double range = hi + noise(*rng);
      pts.push_back((origin + range * d).cast<float>());
    }
  }
  return pts;
}

}  // namespace

TEST(ElevationMap, FusedStepIsAccurateOnMeasuredCells) {
  StepScene scene;
  ElevationMap map(GridSpec{4.0, 4.0, 0.02}, FusionParams{});
  std::mt19937_64 rng(5);
  for (int k = 0; k < 12; ++k) {  // walking forward 0 -> 0.55 m, 6 Hz for 2 s
    const double x = 0.05 * k;
    map.recenter(x, 0.0);
    const Eigen::Vector3d sensor(x + 0.35, 0.0, 0.55);
    map.fuse(castDepth(scene, sensor, 0.0, 30.0 * kPi / 180.0, &rng, 0.002), sensor, k / 6.0);
  }
  double se = 0.0, se_interior = 0.0;
  int n = 0, n_interior = 0;
  for (int r = 0; r < map.rows(); ++r) {
    for (int c = 0; c < map.cols(); ++c) {
      if (!std::isfinite(map.height(r, c))) continue;
      const double x = map.originX() + c * map.resolution(), y = map.originY() + r * map.resolution();
      const double e = map.height(r, c) - scene.height(x, y);
      se += e * e;
      ++n;
      // Cells the edge line crosses have no single true height (part low, part high).
      const double half_width = 0.5 * map.resolution() * (std::abs(std::cos(scene.edge_yaw)) + std::abs(std::sin(scene.edge_yaw)));
      if (std::abs(scene.signedDistance(x, y)) > half_width) {
        se_interior += e * e;
        ++n_interior;
      }
    }
  }
  const double rmse = std::sqrt(se / n), rmse_interior = std::sqrt(se_interior / n_interior);
  std::printf("measured cells %d: RMSE %.4f m over cells not crossed by the edge (%d), %.4f m over all\n", n,
              rmse_interior, n_interior, rmse);
  EXPECT_GT(n, 2000);
  EXPECT_LE(rmse_interior, 0.01);
  EXPECT_LE(rmse, 0.03) << "cells cut by the edge are off by at most part of the rise";
}

TEST(TerrainProcessor, StepEdgeBecomesAFeatureAndRaisesTheCost) {
  StepScene scene;
  ElevationMap map(GridSpec{4.0, 4.0, 0.02}, FusionParams{});
  std::mt19937_64 rng(9);
  for (int k = 0; k < 6; ++k) {
    const Eigen::Vector3d sensor(0.35 + 0.05 * k, 0.0, 0.55);
    map.fuse(castDepth(scene, sensor, 0.0, 30.0 * kPi / 180.0, &rng, 0.002), sensor, k / 6.0);
  }
  TerrainProcessor proc;
  const auto snap = proc.process(map, 0.0, 0.0, 0.0, 0.0);
  ASSERT_FALSE(snap->features.empty()) << "no edge found";
  const TerrainFeature& f = snap->features.front();
  std::printf("feature: (%.3f, %.3f) dz %.3f yaw %.2f deg length %.2f; %zu features\n", f.x, f.y, f.dz,
              f.yaw * 180.0 / kPi, f.length, snap->features.size());
  EXPECT_NEAR(f.dz, scene.rise, 0.02);
  EXPECT_NEAR(f.yaw, scene.edge_yaw, 3.0 * kPi / 180.0);
  EXPECT_LT(std::abs(scene.signedDistance(f.x, f.y)), 0.04) << "feature point off the edge line";
  EXPECT_GT(f.length, 0.5);

  // Cost: high at the edge, low on flat ground on either side.
  auto costAt = [&](double x, double y) {
    const long c = std::lround((x - snap->origin_x) / snap->resolution), r = std::lround((y - snap->origin_y) / snap->resolution);
    return snap->cost[snap->index(static_cast<int>(r), static_cast<int>(c))];
  };
  const double on_edge = costAt(scene.edge_x, 0.0);
  EXPECT_GT(on_edge, 1.0) << "a 0.2 m step smoothed over 4 cm is steep";
  EXPECT_LT(costAt(0.8, 0.0), 0.05);
  EXPECT_LT(costAt(1.6, 0.0), 0.05);
  // Every filled cell is finite.
  for (float h : snap->filled) ASSERT_TRUE(std::isfinite(h));
}

TEST(TerrainProcessor, HolesAreFilledByAMembraneThatReproducesPlanes) {
  ElevationMap map(GridSpec{2.0, 2.0, 0.02}, FusionParams{});
  std::vector<Eigen::Vector3f> pts;
  auto plane = [](double x, double y) { return 0.1 + 0.05 * x - 0.03 * y; };
  for (int r = 0; r < map.rows(); ++r)
    for (int c = 0; c < map.cols(); ++c) {  // one point at every cell centre but in the hole
      const double x = map.originX() + c * map.resolution(), y = map.originY() + r * map.resolution();
      if (!(std::abs(x - 0.2) < 0.25 && std::abs(y + 0.1) < 0.15))
        pts.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(plane(x, y)));
    }
  map.fuse(pts, Eigen::Vector3d(0, 0, 1), 0.0);
  TerrainProcessor proc;
  const auto snap = proc.process(map, 0.0, 0.0, 0.0, 0.0);
  EXPECT_NEAR(snap->knownFraction(), 1.0 - 25.0 * 15.0 / (100.0 * 100.0), 0.01);  // the hole is 25 x 15 cells
  double worst = 0.0;
  for (int r = 0; r < snap->rows; ++r)
    for (int c = 0; c < snap->cols; ++c) {
      if (snap->known[snap->index(r, c)]) continue;
      const double x = snap->origin_x + c * snap->resolution, y = snap->origin_y + r * snap->resolution;
      if (!(std::abs(x - 0.2) < 0.25 && std::abs(y + 0.1) < 0.15)) continue;  // unseen border cells: nearest value
      worst = std::max(worst, std::abs(snap->filled[snap->index(r, c)] - plane(x, y)));
    }
  // A harmonic membrane reproduces a plane (up to the float storage of the heights).
  EXPECT_LT(worst, 1e-4) << "harmonic fill of a plane's hole should stay on the plane";
}

// A 0.20 m step down at x = 0.3 seen from above: the strip just past the edge (x in 0.32-0.40)
// is the riser's shadow, unseen, and runs across the map (so not a membrane hole). It belongs to
// the lower level; with the nearest measured height alone its near half took the top.
TEST(TerrainProcessor, ShadowBeyondAStepDownTakesTheLowerLevel) {
  ElevationMap map(GridSpec{2.0, 2.0, 0.02}, FusionParams{});
  std::vector<Eigen::Vector3f> pts;
  auto truth = [](double x) { return x <= 0.3 + 1e-9 ? 0.2 : 0.0; };
  for (int r = 0; r < map.rows(); ++r)
    for (int c = 0; c < map.cols(); ++c) {
      const double x = map.originX() + c * map.resolution(), y = map.originY() + r * map.resolution();
      if (x > 0.31 && x < 0.41) continue;
      pts.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(truth(x)));
    }
  map.fuse(pts, Eigen::Vector3d(0, 0, 1), 0.0);
  auto filledAt = [](const TerrainSnapshot& s, double x) {
    const long c = std::lround((x - s.origin_x) / s.resolution), r = std::lround((0.0 - s.origin_y) / s.resolution);
    return s.filled[s.index(static_cast<int>(r), static_cast<int>(c))];
  };
  ProcessParams shadow_fill;
  shadow_fill.shadow_fill_radius_m = 0.10;
  const auto before = TerrainProcessor().process(map, 0.0, 0.0, 0.0, 0.0);
  const auto after = TerrainProcessor(shadow_fill).process(map, 0.0, 0.0, 0.0, 0.0);
  EXPECT_NEAR(filledAt(*before, 0.32), 0.2, 1e-4) << "nearest measured: the top, 2 cm past the edge";
  for (double x = 0.32; x < 0.41; x += 0.02) EXPECT_NEAR(filledAt(*after, x), 0.0, 1e-4) << "x " << x;
  EXPECT_NEAR(filledAt(*after, 0.30), 0.2, 1e-4) << "measured cells stay";
}

// The riser cost (ProcessParams::riser_cost_*): on the low side of a 0.20 m step the cost reaches
// out to ~10 cm (H / falloff = 16 cm from the smoothed top), on the high side only the slope
// term's few centimetres.
TEST(TerrainProcessor, RiserCostKeepsFootholdsOffTheLowSideOfAStep) {
  ElevationMap map(GridSpec{2.0, 2.0, 0.02}, FusionParams{});
  std::vector<Eigen::Vector3f> pts;
  for (int r = 0; r < map.rows(); ++r)
    for (int c = 0; c < map.cols(); ++c) {
      const double x = map.originX() + c * map.resolution(), y = map.originY() + r * map.resolution();
      pts.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(x <= 0.3 + 1e-9 ? 0.2 : 0.0));
    }
  map.fuse(pts, Eigen::Vector3d(0, 0, 1), 0.0);
  auto costAt = [](const TerrainSnapshot& s, double x) {
    const long c = std::lround((x - s.origin_x) / s.resolution), r = std::lround((0.0 - s.origin_y) / s.resolution);
    return s.cost[s.index(static_cast<int>(r), static_cast<int>(c))];
  };
  ProcessParams walk;  // the walk's (gaitPreset)
  walk.smooth_sigma_m = 0.025;
  walk.slope_cost_power = 2.0;
  walk.riser_cost_weight = 100.0;
  ProcessParams slope_only = walk;
  slope_only.riser_cost_weight = 0.0;
  const auto sym = TerrainProcessor(slope_only).process(map, 0.0, 0.0, 0.0, 0.0);
  const auto snap = TerrainProcessor(walk).process(map, 0.0, 0.0, 0.0, 0.0);
  std::printf("cost at -6, -4, 0, +4, +6, +10, +18 cm: %.3f %.3f %.3f %.3f %.3f %.3f %.3f (slope only at +6: %.3f)\n", costAt(*snap, 0.24),
              costAt(*snap, 0.26), costAt(*snap, 0.31), costAt(*snap, 0.35), costAt(*snap, 0.37), costAt(*snap, 0.41),
              costAt(*snap, 0.49), costAt(*sym, 0.37));
  EXPECT_GT(costAt(*snap, 0.31), 5.0) << "at the edge";
  EXPECT_GT(costAt(*snap, 0.35), 0.5) << "4 cm on the low side";
  EXPECT_GT(costAt(*snap, 0.37), 10.0 * costAt(*snap, 0.24)) << "6 cm on the low side against 6 cm on the high side";
  EXPECT_LT(costAt(*snap, 0.43), 0.01) << "beyond the reach";
  EXPECT_LT(costAt(*snap, 0.24), 0.1);
  EXPECT_LT(costAt(*sym, 0.37), 0.1) << "the slope term alone is small there";
  EXPECT_NEAR(costAt(*snap, 0.24), costAt(*sym, 0.24), 1e-6) << "the high side gets no riser cost";
}

TEST(ElevationMap, RecenterKeepsWorldHeightsAndSkipsBadPoints) {
  ElevationMap map(GridSpec{1.0, 1.0, 0.05}, FusionParams{});
  std::vector<Eigen::Vector3f> pts{{0.1f, 0.1f, 0.3f}, {NAN, 0.0f, 0.0f}, {0.0f, 0.0f, INFINITY}, {9.0f, 9.0f, 0.0f}};
  EXPECT_EQ(map.fuse(pts, Eigen::Vector3d(0, 0, 1), 1.0), 1u);
  int r, c;
  ASSERT_TRUE(map.cellOf(0.1, 0.1, &r, &c));
  EXPECT_FLOAT_EQ(map.height(r, c), 0.3f);
  map.recenter(0.3, -0.2);
  ASSERT_TRUE(map.cellOf(0.1, 0.1, &r, &c));
  EXPECT_FLOAT_EQ(map.height(r, c), 0.3f);
  map.recenter(5.0, 5.0);  // far away: everything unknown
  for (float h : map.heights()) EXPECT_TRUE(std::isnan(h));
}

TEST(ElevationMap, AgeingGrowsVarianceAndHigherSurfacesWin) {
  FusionParams p;
  ElevationMap map(GridSpec{1.0, 1.0, 0.05}, p);
  std::vector<Eigen::Vector3f> ground{{0.0f, 0.0f, 0.0f}};
  for (int k = 0; k < 5; ++k) map.fuse(ground, Eigen::Vector3d(0, 0, 0.5), 0.1 * k);
  int r, c;
  ASSERT_TRUE(map.cellOf(0.0, 0.0, &r, &c));
  const float v0 = map.variance(r, c);
  map.age(2.5);
  EXPECT_NEAR(map.variance(r, c) - v0, p.process_noise_m2_per_s * 2.5, 1e-6);
  std::vector<Eigen::Vector3f> box{{0.0f, 0.0f, 0.2f}};
  map.fuse(box, Eigen::Vector3d(0, 0, 0.5), 3.0);
  EXPECT_FLOAT_EQ(map.height(r, c), 0.2f);
}

TEST(TerrainProcessor, FootSphereRestingHeightRisesOnlyWithinOneRadiusOfARiser) {
  // Every cell measured: ground 0 for x < 1.0, a 0.20 m step beyond (cells on a 2 cm grid).
  ElevationMap map(GridSpec{2.0, 1.0, 0.02}, FusionParams{});
  map.recenter(1.0, 0.0);
  std::vector<Eigen::Vector3f> pts;
  for (int r = 0; r < map.rows(); ++r)
    for (int c = 0; c < map.cols(); ++c) {
      const double x = map.originX() + c * 0.02, y = map.originY() + r * 0.02;
      pts.emplace_back(static_cast<float>(x), static_cast<float>(y), x > 0.999 ? 0.2f : 0.0f);
    }
  map.fuse(pts, Eigen::Vector3d(1.0, 0.0, 1.0), 0.0);
  ProcessParams p;
  p.foot_radius_m = 0.03;
  TerrainProcessor proc(p);
  const auto s = proc.process(map, 1.0, 0.0, 0.0, 0.0);
  ASSERT_EQ(s->foot.size(), s->filled.size());
  int r, c;
  auto at = [&](double x) {
    EXPECT_TRUE(map.cellOf(x, 0.0, &r, &c));
    return s->foot[s->index(r, c)];
  };
  EXPECT_FLOAT_EQ(at(1.00), 0.2f) << "on the step";
  EXPECT_NEAR(at(0.98), 0.2 + std::sqrt(0.03 * 0.03 - 0.02 * 0.02) - 0.03, 1e-6) << "2 cm off the riser: on its corner";
  EXPECT_FLOAT_EQ(at(0.96), 0.0f) << "4 cm off: the ground";
  for (size_t i = 0; i < s->foot.size(); ++i) ASSERT_GE(s->foot[i], s->filled[i]);
  ProcessParams off;
  TerrainProcessor plain(off);
  EXPECT_TRUE(plain.process(map, 1.0, 0.0, 0.0, 0.0)->foot.empty()) << "0: no foot grid";
}
