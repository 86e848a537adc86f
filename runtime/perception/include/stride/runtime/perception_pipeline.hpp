#pragma once
// The perception thread's work without the thread: depth frames in (checked, transformed to the
// world frame, fused), a terrain snapshot out every cycle (re-centred on the robot, aged, holes
// filled, smoothed, costs and edges), and a coarse height map for telemetry. The runtime's
// perception task calls update() at 6 Hz on its clock.

#include <stride/elevation/elevation_map.hpp>
#include <stride/elevation/terrain_processor.hpp>
#include <stride_lcm/depth_points_t.hpp>
#include <stride_lcm/height_map_t.hpp>

#include <array>
#include <map>
#include <memory>
#include <string>

namespace stride::runtime {

struct PerceptionConfig {
  elevation::GridSpec grid{4.0, 4.0, 0.02};
  elevation::FusionParams fusion{};
  elevation::ProcessParams process{};
  int max_points_per_frame = 200000;
  double max_frame_age_s = 0.5;   // frames older than this at fusion time are dropped
  int coarse_factor = 5;          // telemetry map: every 5th cell (10 cm)
  // Vertical registration to the stance feet: the map's height under the feet in contact minus
  // the feet's own ground height (leg kinematics) is a bias of the depth sensors' poses; its
  // low-passed median is subtracted from the snapshots the planner gets (not from the fused map).
  bool register_to_feet = true;
  double registration_gain = 0.5;      // low-pass per update (6 Hz: ~0.3 s to converge)
  double max_registration_m = 0.15;    // larger residuals are not a bias: ignored
};

// One foot for the registration: where it touches (world; z = bottom of the contact sphere).
struct FootGround {
  double x = 0.0, y = 0.0, z = 0.0;
  bool contact = false;
};
using FootGrounds = std::array<FootGround, 4>;

struct PerceptionCounters {
  int64_t frames_fused = 0;
  int64_t frames_rejected_malformed = 0;  // bad sizes, NaN pose, too many points
  int64_t frames_rejected_stale = 0;      // older than the last of the same sensor, or too old
  int64_t points_fused = 0;
  int64_t snapshots = 0;
};

class PerceptionPipeline {
 public:
  explicit PerceptionPipeline(const PerceptionConfig& config = {});

  // Queues nothing: fuses the frame now (call from the perception thread). Returns false and
  // counts the reason when the frame is rejected. now_s: the runtime clock.
  bool addFrame(const stride_lcm::depth_points_t& frame, double now_s);

  // Re-centres on the robot, ages cells, and processes the map into an immutable snapshot.
  // feet (optional): the registration's measurements; without them the offset is kept.
  std::shared_ptr<const elevation::TerrainSnapshot> update(double now_s, double robot_x, double robot_y, double robot_yaw,
                                                           double ground_height, const FootGrounds* feet = nullptr);
  // The sensors' vertical bias removed from the snapshots (m; map minus feet).
  double verticalOffset() const { return vertical_offset_; }
  double maxAbsVerticalOffset() const { return max_abs_offset_; }

  // Every coarse_factor-th cell of the snapshot's raw map (NaN = unknown), for lcm-spy and logs.
  stride_lcm::height_map_t coarseMap(const elevation::TerrainSnapshot& snapshot, int64_t utime, int64_t seq) const;

  const PerceptionCounters& counters() const { return counters_; }
  double lastFrameTime() const { return last_frame_time_; }  // s, newest fused frame (-inf if none)
  const elevation::ElevationMap& map() const { return map_; }

 private:
  PerceptionConfig config_;
  elevation::ElevationMap map_;
  elevation::TerrainProcessor processor_;
  PerceptionCounters counters_;
  std::map<std::string, int64_t> last_utime_by_sensor_;
  double last_frame_time_;
  double vertical_offset_ = 0.0, max_abs_offset_ = 0.0;
  std::vector<Eigen::Vector3f> world_points_;
};

}  // namespace stride::runtime

namespace stride::runtime {
// Writes raw (unknown in black), filled, smoothed, cost and edge maps of a snapshot as PNGs
// (<prefix>_raw.png, ...), colour-mapped with the height range in the file; features drawn on
// the edge image. Returns the paths written.
std::vector<std::string> writeSnapshotImages(const elevation::TerrainSnapshot& snapshot, const std::string& prefix);
}  // namespace stride::runtime
