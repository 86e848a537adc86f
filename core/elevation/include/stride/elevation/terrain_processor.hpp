#pragma once
// From an elevation map to what the planner and LMTR use (paper Sec. III-E): a raw map with
// holes filled (foothold heights), a smoothed map whose slope gives the foothold cost, and
// terrain edges turned into discrete features o_i (position, height change, yaw).

#include "stride/elevation/elevation_map.hpp"

#include <memory>
#include <vector>

namespace stride::elevation {

// A step edge: a point on the edge line (world), the height change crossing it along the
// direction `yaw` (world, rad, the edge normal), and the edge's length.
struct TerrainFeature {
  double x = 0.0, y = 0.0;
  double dz = 0.0;
  double yaw = 0.0;
  double length = 0.0;
};

struct ProcessParams {
  // Foothold cost = weight * |grad h_smooth|^power, h_smooth the filled map blurred by sigma.
  // The walking stack's walk uses power 2 at sigma 0.025 m (BoxTerrain's edge-cost profile: a
  // 0.20 m step ~8 at the edge, 0.3 at 4 cm); with power 1 at 0.04 m (these defaults, the trot's)
  // 0.2 is still 8 cm away and the walk's hind feet stepped in place 8 cm before the perceived
  // edge of step_down_0.20 for 10 s, then crossed within 1 cm of it.
  double smooth_sigma_m = 0.04;
  double slope_cost_weight = 1.0;
  double slope_cost_power = 1.0;
  // Plus riser_cost_weight * r^2 on the low side of a riser: r = max over q of h(q) - falloff |p - q|
  // less h(p) (h_smooth, distances 4-neighbour); at weight 100 (the walk's) past a 0.20 m step the
  // cost is 0.8 at 4 cm, 0.3 at 6 cm, 0 at 10 cm. Without it the perceived walk down fell: a front
  // foot landed 9.5 cm past the edge and its shank caught the edge. 0: off.
  double riser_cost_weight = 0.0;
  double riser_cost_falloff = 1.25;  // m of height per m of distance
  double unknown_ground_weight = 0.0;  // pull of hole cells towards the ground height (0: pure membrane)
  double max_hole_area_m2 = 0.5;     // unknown regions up to this size inside the map are holes
                                     // (membrane fill); the rest takes the nearest measured height
  // An unknown cell with a filled height at least edge_min_step_m lower within this radius takes
  // that lowest height: the unseen strip beyond a step down (the riser's shadow from a camera
  // above) belongs to the lower level. With the nearest measured height alone its near half took
  // the top's height and moved the edge out by half the shadow (step_down_0.20: perceived 6-8 cm
  // beyond the true edge). 0 (default): off; the walk uses 0.10 m.
  double shadow_fill_radius_m = 0.0;
  double edge_min_step_m = 0.04;     // a height change at least this large across 2 cells is an edge
  double edge_min_length_m = 0.25;   // shorter edge segments are discarded
  double edge_probe_m = 0.08;        // dz is measured this far either side of the edge
  int max_features = 8;
  // > 0: the planner's height is the resting height of a foot sphere of this radius (its centre
  // height minus the radius): the filled map dilated by a spherical cap, so a foot next to a
  // riser sits on the corner, and swings are kept off edges by the foot's size. 0: the filled map.
  double foot_radius_m = 0.0;
  // > 0: also a clearance grid, the filled map's maximum over a disc of this radius, which the
  // planner's swing samples keep above (Terrain::clearanceSample): the foot radius plus a margin.
  double clearance_radius_m = 0.0;
};

// An immutable, self-contained terrain snapshot: it crosses from the perception thread to the
// MPC thread behind a shared_ptr<const TerrainSnapshot>.
struct TerrainSnapshot {
  int rows = 0, cols = 0;
  double resolution = 0.0;
  double origin_x = 0.0, origin_y = 0.0;  // centre of cell (0, 0), world
  double map_time = 0.0;                  // s, newest fused measurement
  double robot_x = 0.0, robot_y = 0.0, robot_yaw = 0.0;  // pose the map was centred on
  std::vector<float> raw;       // fused heights, NaN = unknown
  std::vector<uint8_t> known;   // 1 where raw is measured
  std::vector<float> filled;    // holes filled (every cell finite)
  std::vector<float> foot;      // foot-sphere resting height (empty unless foot_radius_m > 0)
  std::vector<float> clearance; // filled map widened by clearance_radius_m (empty unless > 0)
  std::vector<float> smooth;    // smoothed filled map
  std::vector<float> slope;     // |grad smooth|
  std::vector<float> cost;      // foothold cost
  std::vector<uint8_t> edges;   // edge mask (255 = edge)
  std::vector<TerrainFeature> features;  // nearest first (to robot_x, robot_y)
  size_t index(int r, int c) const { return static_cast<size_t>(r) * static_cast<size_t>(cols) + static_cast<size_t>(c); }
  double knownFraction() const;
};

class TerrainProcessor {
 public:
  explicit TerrainProcessor(const ProcessParams& params = {});
  ~TerrainProcessor();
  TerrainProcessor(const TerrainProcessor&) = delete;
  TerrainProcessor& operator=(const TerrainProcessor&) = delete;

  // ground_height: height that far unknown regions relax to (e.g. the stance feet's mean height).
  std::shared_ptr<const TerrainSnapshot> process(const ElevationMap& map, double robot_x, double robot_y,
                                                 double robot_yaw, double ground_height);

  const ProcessParams& params() const { return params_; }

  struct Impl;  // work buffers and the sparse solver, reused across cycles

 private:
  ProcessParams params_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace stride::elevation
