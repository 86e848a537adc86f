#include "stride/elevation/height_map_terrain.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace stride::elevation {

namespace {
// Uniform cubic B-spline basis and its first two derivatives at t in [0, 1).
void basis(double t, double b[4], double db[4], double ddb[4]) {
  const double t2 = t * t, t3 = t2 * t, u = 1.0 - t;
  b[0] = u * u * u / 6.0;
  b[1] = (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0;
  b[2] = (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0;
  b[3] = t3 / 6.0;
  db[0] = -0.5 * u * u;
  db[1] = 1.5 * t2 - 2.0 * t;
  db[2] = -1.5 * t2 + t + 0.5;
  db[3] = 0.5 * t2;
  ddb[0] = u;
  ddb[1] = 3.0 * t - 2.0;
  ddb[2] = -3.0 * t + 1.0;
  ddb[3] = t;
}
}  // namespace

HeightMapTerrain::HeightMapTerrain(std::shared_ptr<const TerrainSnapshot> snapshot, double offset_m)
    : snap_(std::move(snapshot)), offset_(offset_m) {
  if (!snap_ || snap_->rows < 4 || snap_->cols < 4 || snap_->filled.size() != static_cast<size_t>(snap_->rows * snap_->cols) ||
      snap_->cost.size() != snap_->filled.size() || (!snap_->foot.empty() && snap_->foot.size() != snap_->filled.size()) ||
      (!snap_->clearance.empty() && snap_->clearance.size() != snap_->filled.size())) {
    throw std::invalid_argument("HeightMapTerrain: snapshot missing or its grids are inconsistent");
  }
}

terrain::HeightSample HeightMapTerrain::evalSpline(const std::vector<float>& g, double x, double y) const {
  const TerrainSnapshot& s = *snap_;
  // Outside the map the grid is extended by its border values (the spline flattens out there).
  const double fc = std::clamp((x - s.origin_x) / s.resolution, 0.0, s.cols - 1.0);
  const double fr = std::clamp((y - s.origin_y) / s.resolution, 0.0, s.rows - 1.0);
  const bool inside_x = fc > 0.0 && fc < s.cols - 1.0, inside_y = fr > 0.0 && fr < s.rows - 1.0;
  const int c = std::min(static_cast<int>(std::floor(fc)), s.cols - 2), r = std::min(static_cast<int>(std::floor(fr)), s.rows - 2);
  double bx[4], dbx[4], ddbx[4], by[4], dby[4], ddby[4];
  basis(fc - c, bx, dbx, ddbx);
  basis(fr - r, by, dby, ddby);
  terrain::HeightSample out;
  double h = 0, hx = 0, hy = 0, hxx = 0, hxy = 0, hyy = 0;
  for (int i = 0; i < 4; ++i) {
    const int rr = std::clamp(r - 1 + i, 0, s.rows - 1);
    for (int j = 0; j < 4; ++j) {
      const int cc = std::clamp(c - 1 + j, 0, s.cols - 1);
      const double v = g[s.index(rr, cc)];
      h += by[i] * bx[j] * v;
      hx += by[i] * dbx[j] * v;
      hy += dby[i] * bx[j] * v;
      hxx += by[i] * ddbx[j] * v;
      hxy += dby[i] * dbx[j] * v;
      hyy += ddby[i] * bx[j] * v;
    }
  }
  const double inv = 1.0 / s.resolution;
  out.height = h;
  out.gradient = Eigen::Vector2d(inside_x ? hx * inv : 0.0, inside_y ? hy * inv : 0.0);
  out.hessian << (inside_x ? hxx * inv * inv : 0.0), (inside_x && inside_y ? hxy * inv * inv : 0.0),
      (inside_x && inside_y ? hxy * inv * inv : 0.0), (inside_y ? hyy * inv * inv : 0.0);
  return out;
}

double HeightMapTerrain::height(double x, double y) const { return evalSpline(heights(), x, y).height + offset_; }
Eigen::Vector2d HeightMapTerrain::heightGradient(double x, double y) const { return evalSpline(heights(), x, y).gradient; }
Eigen::Matrix2d HeightMapTerrain::heightHessian(double x, double y) const { return evalSpline(heights(), x, y).hessian; }
terrain::HeightSample HeightMapTerrain::sample(double x, double y) const {
  terrain::HeightSample s = evalSpline(heights(), x, y);
  s.height += offset_;
  return s;
}
terrain::HeightSample HeightMapTerrain::clearanceSample(double x, double y, double /*radius*/) const {
  if (snap_->clearance.empty()) return sample(x, y);
  terrain::HeightSample s = evalSpline(snap_->clearance, x, y);
  s.height += offset_;
  return s;
}
double HeightMapTerrain::footholdCost(double x, double y) const { return evalSpline(snap_->cost, x, y).height; }
Eigen::Vector2d HeightMapTerrain::footholdCostGradient(double x, double y) const { return evalSpline(snap_->cost, x, y).gradient; }

std::string HeightMapTerrain::describe() const {
  std::ostringstream os;
  os << "height map " << snap_->cols << "x" << snap_->rows << " @ " << snap_->resolution << " m, origin (" << snap_->origin_x
     << ", " << snap_->origin_y << "), map time " << snap_->map_time << " s, " << snap_->features.size() << " edge features";
  if (offset_ != 0.0) os << ", offset " << offset_ << " m";
  return os.str();
}

}  // namespace stride::elevation
