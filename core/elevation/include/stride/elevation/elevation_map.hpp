#pragma once
// Robot-centric 2.5D elevation map: depth points fused per cell with a 1D Kalman filter, ageing
// of old cells, and re-centring by whole cells. Pure and single-threaded: the perception thread
// owns one instance; the MPC sees immutable snapshots made from it (terrain_processor.hpp).

#include <Eigen/Core>

#include <cstddef>
#include <vector>

namespace stride::elevation {

struct GridSpec {
  double length_x = 4.0;     // m
  double length_y = 4.0;     // m
  double resolution = 0.02;  // m per cell
  int cols() const;
  int rows() const;
};

struct FusionParams {
  double sigma_base = 0.003;         // m, measurement noise at zero range
  double sigma_per_m2 = 0.002;       // m per m^2 of range (depth noise grows ~ range^2)
  double process_noise_m2_per_s = 1e-4;  // variance added per second without updates (ageing)
  double outlier_mahalanobis = 3.0;  // beyond: higher measurement resets the cell, lower inflates it
  double max_variance = 1.0;         // m^2, a cell this uncertain is treated as unknown
  double min_height = -2.0;          // m, world z range accepted
  double max_height = 2.0;
};

class ElevationMap {
 public:
  ElevationMap(const GridSpec& spec, const FusionParams& params);

  // Moves the map so (x, y) is in its centre cell, by whole cells: cells leaving are dropped,
  // cells entering are unknown. Heights keep their world position exactly.
  void recenter(double x, double y);

  // Fuses points given in the world frame, measured from sensor_origin at time t (s).
  // Non-finite points and points outside the map or the height range are skipped.
  // Returns the number of points fused.
  size_t fuse(const std::vector<Eigen::Vector3f>& points_world, const Eigen::Vector3d& sensor_origin, double t);

  // Grows every cell's variance by the time since its last update (call before snapshots).
  void age(double t);

  void clear();

  int rows() const { return rows_; }
  int cols() const { return cols_; }
  double resolution() const { return res_; }
  // World position of the centre of cell (0, 0); cell (r, c) is at origin + (c, r) * resolution.
  double originX() const { return origin_x_; }
  double originY() const { return origin_y_; }
  // NaN where unknown.
  float height(int r, int c) const { return height_[idx(r, c)]; }
  float variance(int r, int c) const { return variance_[idx(r, c)]; }
  double lastUpdate(int r, int c) const { return stamp_[idx(r, c)]; }
  bool cellOf(double x, double y, int* r, int* c) const;
  const std::vector<float>& heights() const { return height_; }  // row-major, rows x cols
  const std::vector<float>& variances() const { return variance_; }
  double time() const { return time_; }  // newest fused measurement time

 private:
  size_t idx(int r, int c) const { return static_cast<size_t>(r) * static_cast<size_t>(cols_) + static_cast<size_t>(c); }
  FusionParams params_;
  int rows_, cols_;
  double res_;
  double origin_x_ = 0.0, origin_y_ = 0.0;
  double time_ = 0.0, aged_to_ = 0.0;
  std::vector<float> height_, variance_, scratch_h_, scratch_v_;
  std::vector<double> stamp_, scratch_s_;
};

}  // namespace stride::elevation
