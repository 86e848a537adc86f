#pragma once
// The planner's Terrain over a perceived height map: height and foothold cost are uniform cubic
// B-splines over the snapshot's filled and cost grids, so height, gradient and Hessian are
// continuous everywhere (C2) and the planner's finite-difference checks hold. A B-spline
// approximates: it reproduces planes exactly and rounds a step over +-2 cells. The height grid is
// the snapshot's foot-sphere resting height when it has one, else the filled map.

#include "stride/elevation/terrain_processor.hpp"

#include <stride/terrain/terrain.hpp>

#include <memory>

namespace stride::elevation {

class HeightMapTerrain final : public terrain::Terrain {
 public:
  // offset_m: added to every height (fault injection: the map is wrong by this much).
  explicit HeightMapTerrain(std::shared_ptr<const TerrainSnapshot> snapshot, double offset_m = 0.0);
  double height(double x, double y) const override;
  Eigen::Vector2d heightGradient(double x, double y) const override;
  Eigen::Matrix2d heightHessian(double x, double y) const override;
  terrain::HeightSample sample(double x, double y) const override;
  // From the snapshot's clearance grid when it has one (widened by the processor's
  // clearance_radius_m, whatever radius is asked), else the height.
  terrain::HeightSample clearanceSample(double x, double y, double radius) const override;
  double footholdCost(double x, double y) const override;
  Eigen::Vector2d footholdCostGradient(double x, double y) const override;
  std::string describe() const override;
  const TerrainSnapshot& snapshot() const { return *snap_; }

 private:
  terrain::HeightSample evalSpline(const std::vector<float>& grid, double x, double y) const;
  const std::vector<float>& heights() const { return snap_->foot.empty() ? snap_->filled : snap_->foot; }
  std::shared_ptr<const TerrainSnapshot> snap_;
  double offset_;
};

}  // namespace stride::elevation
