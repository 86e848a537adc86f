#pragma once
// The onboard perception thread's state (the thread itself is a PeriodicTask of the walking
// stack): depth frames received on LCM by a thread of its own, fused and processed at each 6 Hz
// release into an immutable snapshot, whose HeightMapTerrain the MPC takes; a coarse height map
// on STRIDE_HEIGHT_MAP per release.
//
// Lockstep determinism: the simulator publishes the depth of tick n before the state of tick n
// on one socket, so this object also listens to STRIDE_STATE: once it has heard a state stamped
// >= t, every depth frame stamped <= t has been received (or was never sent). release(t) waits
// for that watermark and fuses exactly the frames stamped <= t, in (stamp, sensor) order, so the
// map of release t depends on sim time alone, with or without dropouts. The MPC then takes the
// snapshot of the newest release <= its own release time (the caller waits for it).

#include <stride/elevation/height_map_terrain.hpp>
#include <stride/runtime/perception_pipeline.hpp>
#include <stride_lcm/depth_points_t.hpp>
#include <stride_lcm/robot_state_t.hpp>

#include <nlohmann/json.hpp>

#include <atomic>
#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace lcm {
class LCM;
class ReceiveBuffer;
}  // namespace lcm

namespace stride::runtime {

// Where the map is centred and what far unknown terrain relaxes to.
struct PerceptionPose {
  double x = 0.0, y = 0.0, yaw = 0.0;
  double ground = 0.0;  // m, height of the ground under the stance feet
  FootGrounds feet{};   // for the map's vertical registration (perception_pipeline.hpp)
  bool have_feet = false;
};

struct PerceptionRuntimeConfig {
  PerceptionConfig pipeline;
  bool lockstep = true;
  std::string lcm_url;
  double watermark_timeout_s = 5.0;  // lockstep: wall time to wait for the state stream to reach t
  double dropout_gap_s = 0.5;        // a sensor without frames this long is in a dropout
  // Fault injection (receiving side): frames stamped in [from, from + duration) are discarded
  // as if the sensors had stopped (the simulator has no dropout switch yet).
  double ignore_depth_from_s = -1.0;
  double ignore_depth_for_s = 0.0;
  double keep_snapshot_every_s = 1.0;  // snapshots kept for the end-of-run map check
  // Real time: the runtime clock (s). The robot side stamps depth with its own clock; the offset
  // to the runtime clock is tracked from the state stream (smallest receive - stamp difference,
  // slowly following increases) and depth stamps are moved onto the runtime clock with it.
  std::function<double()> now_s;
};

class PerceptionRuntime {
 public:
  // pose(t, &p): the robot at runtime time t (lockstep: waits for that state); false: none.
  using PoseFn = std::function<bool(double t, PerceptionPose* pose)>;
  PerceptionRuntime(const PerceptionRuntimeConfig& config, PoseFn pose);
  ~PerceptionRuntime();
  PerceptionRuntime(const PerceptionRuntime&) = delete;
  PerceptionRuntime& operator=(const PerceptionRuntime&) = delete;

  void start();  // the LCM receive thread
  void stop();   // unblocks waits, joins; idempotent

  // The PeriodicTask body at runtime time t (s).
  void release(double t);

  // The MPC side: the terrain of the newest snapshot (lockstep: of the newest release at or
  // before t, so a release the perception thread ran ahead of the MPC does not depend on thread
  // timing); nullptr before the first release. Records the map's age at time t of use.
  std::shared_ptr<const elevation::HeightMapTerrain> terrainForPlanner(double t);
  std::shared_ptr<const elevation::TerrainSnapshot> newestSnapshot() const;

  int64_t framesFused() const { return frames_fused_.load(); }
  int64_t framesReceived() const { return frames_received_.load(); }

  // Height of the true scene at (x, y) for the end-of-run map check (evaluation only: the
  // runtime never plans on it). Empty: no check.
  using TruthFn = std::function<double(double x, double y)>;
  // After stop(): updates, timing, map age at use, frames, dropouts, and (with truth) the map
  // RMSE on measured cells against the scene.
  nlohmann::json summary(const TruthFn& truth) const;

 private:
  void lcmLoop();
  // Raw subscriptions decoded with decodeUntrusted: a forged string length must not end the
  // process (lcm-gen's decoders throw; out of a typed handler that is std::terminate).
  void onDepthRaw(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void onStateRaw(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void onDepth(const stride_lcm::depth_points_t* msg);
  void onState(const stride_lcm::robot_state_t* msg);

  PerceptionRuntimeConfig config_;
  PoseFn pose_;
  PerceptionPipeline pipeline_;
  std::unique_ptr<lcm::LCM> lcm_;
  std::thread lcm_thread_;
  std::atomic<bool> stop_{false};
  bool started_ = false, stopped_ = false;

  // Receive side (LCM thread) -> release (perception thread).
  mutable std::mutex rx_mutex_;
  std::condition_variable rx_cv_;
  std::deque<stride_lcm::depth_points_t> queue_;
  double watermark_s_ = -1e300;  // newest state time heard
  double clock_offset_s_ = 0.0;   // real time: runtime clock minus robot-side stamps
  bool have_offset_ = false;
  std::atomic<int64_t> frames_received_{0}, frames_ignored_fault_{0}, frames_undecodable_{0};

  // Release side (perception thread).
  std::atomic<int64_t> frames_fused_{0};
  int64_t updates_ = 0, watermark_timeouts_ = 0, no_pose_ = 0, seq_ = 0;
  std::vector<double> update_ms_;
  struct SensorGap {
    double last_stamp = -1e300;
    bool in_dropout = false;
  };
  std::map<std::string, SensorGap> sensors_;
  int64_t dropouts_ = 0;
  double longest_gap_s_ = 0.0;
  std::vector<std::shared_ptr<const elevation::TerrainSnapshot>> kept_;
  double last_kept_ = -1e300;

  // Hand-over to the MPC.
  mutable std::mutex snap_mutex_;
  struct Published {
    double t = -1e300;  // release time
    std::shared_ptr<const elevation::TerrainSnapshot> snapshot;
    std::shared_ptr<const elevation::HeightMapTerrain> terrain;
  };
  std::deque<Published> published_;  // the last few releases, oldest first
  std::vector<double> map_age_ms_;  // at each MPC use (MPC thread, under snap_mutex_)
};

// Map accuracy of one snapshot against true heights: RMSE over measured cells, with and without
// the cells next to a true height change (a 2 cm cell across a step edge has no single height).
struct MapAccuracy {
  int cells = 0, cells_off_edges = 0;
  double rmse_m = 0.0, rmse_off_edges_m = 0.0, max_abs_off_edges_m = 0.0;
};
MapAccuracy mapAccuracy(const elevation::TerrainSnapshot& snapshot, const PerceptionRuntime::TruthFn& truth,
                        double edge_step_m = 0.01);

}  // namespace stride::runtime
