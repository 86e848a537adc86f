#include <stride/terrain/terrain.hpp>

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace stride::terrain {

Eigen::Matrix2d Terrain::heightHessian(double x, double y) const {
  const double h = 1e-5;
  Eigen::Matrix2d H;
  H.col(0) = (heightGradient(x + h, y) - heightGradient(x - h, y)) / (2 * h);
  H.col(1) = (heightGradient(x, y + h) - heightGradient(x, y - h)) / (2 * h);
  return 0.5 * (H + H.transpose());
}

HeightSample Terrain::sample(double x, double y) const {
  return {height(x, y), heightGradient(x, y), heightHessian(x, y)};
}

Eigen::Vector3d Terrain::normal(double x, double y) const {
  const Eigen::Vector2d g = heightGradient(x, y);
  return Eigen::Vector3d(-g.x(), -g.y(), 1.0).normalized();
}

std::string FlatTerrain::describe() const {
  std::ostringstream s;
  s << "flat(z=" << z_ << ")";
  return s.str();
}

BoxTerrain::BoxTerrain(double ground_z, std::vector<Box> boxes, double edge_width, double cost_width,
                       double edge_cost_weight)
    : ground_z_(ground_z), boxes_(std::move(boxes)), edge_width_(edge_width), cost_width_(cost_width),
      edge_cost_weight_(edge_cost_weight) {
  if (!std::isfinite(ground_z_)) throw std::invalid_argument("BoxTerrain: ground height is not finite");
  if (!(edge_width_ > 0.0) || !(cost_width_ > 0.0))
    throw std::invalid_argument("BoxTerrain: edge_width and cost_width must be > 0");
  for (size_t i = 0; i < boxes_.size(); ++i) {
    const Box& b = boxes_[i];
    if (!b.center.allFinite() || !b.size.allFinite() || !std::isfinite(b.yaw))
      throw std::invalid_argument("BoxTerrain: box " + std::to_string(i) + " has a non-finite value");
    if ((b.size.array() <= 0.0).any())
      throw std::invalid_argument("BoxTerrain: box " + std::to_string(i) + " has a size <= 0");
  }
}

namespace {
// Smooth 1D indicator of |u| <= a with a transition of width w centred on the edge, and its
// first two derivatives with respect to u. Quintic smoothstep: C2.
struct Step1 {
  double v, d, dd;
};
Step1 indicator(double u, double a, double w) {
  const double sgn = u < 0 ? -1.0 : 1.0;
  const double z = (a - std::abs(u)) / w + 0.5;
  if (z <= 0.0) return {0.0, 0.0, 0.0};
  if (z >= 1.0) return {1.0, 0.0, 0.0};
  const double z2 = z * z, z3 = z2 * z;
  const double v = z3 * (10.0 - 15.0 * z + 6.0 * z2);
  const double dz = 30.0 * z2 * (1.0 - z) * (1.0 - z);  // d v / d z
  const double ddz = 60.0 * z * (1.0 - z) * (1.0 - 2.0 * z);
  const double zu = -sgn / w;  // dz/du
  return {v, dz * zu, ddz * zu * zu};
}
}  // namespace

HeightSample BoxTerrain::eval(double x, double y, double width, double grow) const {
  HeightSample best;
  best.height = ground_z_;
  for (const Box& b : boxes_) {
    const double top = b.center.z() + 0.5 * b.size.z();
    const double rise = top - ground_z_;
    if (rise <= 0.0) continue;
    const double c = std::cos(b.yaw), s = std::sin(b.yaw);
    const double dx = x - b.center.x(), dy = y - b.center.y();
    const double ux = c * dx + s * dy, uy = -s * dx + c * dy;
    const Step1 ix = indicator(ux, 0.5 * b.size.x() + grow, width);
    const Step1 iy = indicator(uy, 0.5 * b.size.y() + grow, width);
    const double h = ground_z_ + rise * ix.v * iy.v;
    if (h <= best.height) continue;
    // Derivatives in the box frame, then rotated to the world: u = Rt (p - c).
    Eigen::Vector2d gu(rise * ix.d * iy.v, rise * ix.v * iy.d);
    Eigen::Matrix2d Hu;
    Hu << rise * ix.dd * iy.v, rise * ix.d * iy.d, rise * ix.d * iy.d, rise * ix.v * iy.dd;
    Eigen::Matrix2d Rt;
    Rt << c, s, -s, c;
    best.height = h;
    best.gradient = Rt.transpose() * gu;
    best.hessian = Rt.transpose() * Hu * Rt;
  }
  return best;
}

double BoxTerrain::footholdCost(double x, double y) const {
  const HeightSample w = eval(x, y, cost_width_);
  return edge_cost_weight_ * w.gradient.squaredNorm();
}

Eigen::Vector2d BoxTerrain::footholdCostGradient(double x, double y) const {
  const HeightSample w = eval(x, y, cost_width_);
  return edge_cost_weight_ * 2.0 * w.hessian * w.gradient;
}

std::string BoxTerrain::describe() const {
  std::ostringstream s;
  s << "boxes(ground=" << ground_z_ << ", n=" << boxes_.size() << ")";
  return s.str();
}

}  // namespace stride::terrain
