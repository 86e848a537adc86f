#pragma once
// The terrain as the planner sees it: a height field z = h(x, y) with its derivatives, and a
// foothold cost c(x, y) >= 0 with its gradient (high near edges and on slopes). Analytic terrains
// live here; height maps (perception) implement the same interface.

#include <Eigen/Core>

#include <memory>
#include <string>
#include <vector>

namespace stride::terrain {

struct HeightSample {
  double height = 0.0;
  Eigen::Vector2d gradient = Eigen::Vector2d::Zero();  // (dh/dx, dh/dy)
  Eigen::Matrix2d hessian = Eigen::Matrix2d::Zero();
};

class Terrain {
 public:
  virtual ~Terrain() = default;
  virtual double height(double x, double y) const = 0;
  virtual Eigen::Vector2d heightGradient(double x, double y) const = 0;
  // Needed for the derivative of the terrain normal (friction cone). The default takes central
  // differences of heightGradient; analytic terrains override it.
  virtual Eigen::Matrix2d heightHessian(double x, double y) const;
  virtual HeightSample sample(double x, double y) const;
  virtual double footholdCost(double /*x*/, double /*y*/) const { return 0.0; }
  virtual Eigen::Vector2d footholdCostGradient(double /*x*/, double /*y*/) const {
    return Eigen::Vector2d::Zero();
  }
  virtual std::string describe() const = 0;
  // What the centre of a swinging foot sphere of this radius must stay above, less the radius:
  // the terrain widened by the sphere, so samples along a swing keep the foot off risers and
  // corners (the height itself says nothing about a riser 2 cm ahead). The default is the height
  // (planes; height maps whose heights already are foot-sphere resting heights).
  virtual HeightSample clearanceSample(double x, double y, double /*radius*/) const { return sample(x, y); }

  // Unit normal (-h_x, -h_y, 1)/|.| at a point.
  Eigen::Vector3d normal(double x, double y) const;
};

using TerrainPtr = std::shared_ptr<const Terrain>;

class FlatTerrain final : public Terrain {
 public:
  explicit FlatTerrain(double z = 0.0) : z_(z) {}
  double height(double, double) const override { return z_; }
  Eigen::Vector2d heightGradient(double, double) const override { return Eigen::Vector2d::Zero(); }
  Eigen::Matrix2d heightHessian(double, double) const override { return Eigen::Matrix2d::Zero(); }
  std::string describe() const override;

 private:
  double z_;
};

// Axis-aligned-in-yaw boxes standing on a ground plane. Edges are smoothed over edge_width (a
// quintic step, C2) so height, gradient and Hessian exist everywhere; where boxes overlap the
// higher one counts. The foothold cost is edge_cost_weight * |grad h_wide|^2, where h_wide is the
// same terrain smoothed over cost_width: high near edges, zero on flat tops and the ground.
struct Box {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Vector3d size = Eigen::Vector3d::Ones();
  double yaw = 0.0;  // rad
};

class BoxTerrain final : public Terrain {
 public:
  BoxTerrain(double ground_z, std::vector<Box> boxes, double edge_width = 0.02, double cost_width = 0.10,
             double edge_cost_weight = 1.0);
  double height(double x, double y) const override { return eval(x, y, edge_width_).height; }
  Eigen::Vector2d heightGradient(double x, double y) const override { return eval(x, y, edge_width_).gradient; }
  Eigen::Matrix2d heightHessian(double x, double y) const override { return eval(x, y, edge_width_).hessian; }
  HeightSample sample(double x, double y) const override { return eval(x, y, edge_width_); }
  // Every box at full height out to the radius beyond its sides, then down over
  // clearance_width (wider than the edges: gentler gradients for the planner, and conservative).
  HeightSample clearanceSample(double x, double y, double radius) const override {
    return eval(x, y, clearance_width_, radius + 0.5 * clearance_width_);
  }
  double footholdCost(double x, double y) const override;
  Eigen::Vector2d footholdCostGradient(double x, double y) const override;
  std::string describe() const override;
  const std::vector<Box>& boxes() const { return boxes_; }

 private:
  HeightSample eval(double x, double y, double width, double grow = 0.0) const;
  double ground_z_;
  std::vector<Box> boxes_;
  double edge_width_, cost_width_, edge_cost_weight_;
  double clearance_width_ = 0.04;
};

}  // namespace stride::terrain
