#include "stride/runtime/perception_runtime.hpp"

#include <stride/runtime/lcm_decode.hpp>
#include <stride/runtime/timing_recorder.hpp>
#include <stride_lcm/channels.hpp>

#include <lcm/lcm-cpp.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

namespace stride::runtime {

namespace {
double wallMs(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}
nlohmann::json percentiles(const std::vector<double>& v) {
  const Summary3 s = summarize(v);
  return {{"p50", s.p50}, {"p99", s.p99}, {"max", s.max}};
}
}  // namespace

PerceptionRuntime::PerceptionRuntime(const PerceptionRuntimeConfig& config, PoseFn pose)
    : config_(config), pose_(std::move(pose)), pipeline_(config.pipeline) {
  if (!pose_) throw std::invalid_argument("PerceptionRuntime: a pose function is required");
  lcm_ = std::make_unique<lcm::LCM>(config_.lcm_url);
  if (!lcm_->good()) throw std::runtime_error("PerceptionRuntime: LCM init failed for " + config_.lcm_url);
  update_ms_.reserve(100000);
  map_age_ms_.reserve(100000);
  kept_.reserve(4096);
}

PerceptionRuntime::~PerceptionRuntime() { stop(); }

void PerceptionRuntime::start() {
  if (started_) return;
  started_ = true;
  lcm_->subscribe(stride_lcm::channels::kDepthFront, &PerceptionRuntime::onDepthRaw, this);
  lcm_->subscribe(stride_lcm::channels::kDepthRear, &PerceptionRuntime::onDepthRaw, this);
  // Lockstep: the watermark; real time: the robot side's clock offset.
  if (config_.lockstep || config_.now_s) lcm_->subscribe(stride_lcm::channels::kState, &PerceptionRuntime::onStateRaw, this);
  lcm_thread_ = std::thread([this] { lcmLoop(); });
}

void PerceptionRuntime::stop() {
  if (stopped_) return;
  stopped_ = true;
  stop_.store(true);
  rx_cv_.notify_all();
  if (lcm_thread_.joinable()) lcm_thread_.join();
}

void PerceptionRuntime::lcmLoop() {
  while (!stop_.load()) lcm_->handleTimeout(50);
}

void PerceptionRuntime::onDepthRaw(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  stride_lcm::depth_points_t msg;
  if (decodeUntrusted(&msg, rbuf->data, static_cast<int>(rbuf->data_size)) < 0) {
    frames_received_.fetch_add(1);
    frames_undecodable_.fetch_add(1);
    return;
  }
  onDepth(&msg);
}

void PerceptionRuntime::onStateRaw(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  stride_lcm::robot_state_t msg;
  if (decodeUntrusted(&msg, rbuf->data, static_cast<int>(rbuf->data_size)) < 0) return;
  onState(&msg);
}

void PerceptionRuntime::onDepth(const stride_lcm::depth_points_t* msg) {
  frames_received_.fetch_add(1);
  const double t = static_cast<double>(msg->utime) * 1e-6;
  if (config_.ignore_depth_for_s > 0.0 && t >= config_.ignore_depth_from_s &&
      t < config_.ignore_depth_from_s + config_.ignore_depth_for_s) {
    frames_ignored_fault_.fetch_add(1);
    return;
  }
  std::lock_guard<std::mutex> lock(rx_mutex_);
  queue_.push_back(*msg);
  if (!config_.lockstep && config_.now_s) {
    if (!have_offset_) {  // no state heard yet: this frame's own receive time
      clock_offset_s_ = config_.now_s() - t;
      have_offset_ = true;
    }
    queue_.back().utime += static_cast<int64_t>(std::llround(clock_offset_s_ * 1e6));
  }
  // Should the perception thread stall, keep the newest frames only (bounded memory).
  while (queue_.size() > 64) queue_.pop_front();
}

void PerceptionRuntime::onState(const stride_lcm::robot_state_t* msg) {
  const double t = static_cast<double>(msg->utime) * 1e-6;
  {
    std::lock_guard<std::mutex> lock(rx_mutex_);
    if (!config_.lockstep && config_.now_s && std::isfinite(t)) {
      const double sample = config_.now_s() - t;
      if (!have_offset_ || sample < clock_offset_s_) clock_offset_s_ = sample;
      else clock_offset_s_ += 1e-3 * (sample - clock_offset_s_);  // a robot side falling behind
      have_offset_ = true;
    }
    if (!(t > watermark_s_)) return;
    watermark_s_ = t;
  }
  rx_cv_.notify_all();
}

void PerceptionRuntime::release(double t) {
  std::vector<stride_lcm::depth_points_t> frames;
  {
    std::unique_lock<std::mutex> lock(rx_mutex_);
    if (config_.lockstep) {
      const bool reached = rx_cv_.wait_for(lock, std::chrono::duration<double>(config_.watermark_timeout_s),
                                           [&] { return stop_.load() || watermark_s_ >= t - 1e-9; });
      if (!reached) ++watermark_timeouts_;
    }
    // Frames stamped <= t, oldest first; later ones wait for their release.
    for (auto it = queue_.begin(); it != queue_.end();) {
      if (static_cast<double>(it->utime) * 1e-6 <= t + 1e-9) {
        frames.push_back(std::move(*it));
        it = queue_.erase(it);
      } else {
        ++it;
      }
    }
  }
  const auto w0 = std::chrono::steady_clock::now();
  std::sort(frames.begin(), frames.end(), [](const stride_lcm::depth_points_t& a, const stride_lcm::depth_points_t& b) {
    return a.utime != b.utime ? a.utime < b.utime : a.sensor_name < b.sensor_name;
  });
  for (const auto& f : frames) {
    if (!pipeline_.addFrame(f, t)) continue;
    frames_fused_.fetch_add(1);
    SensorGap& g = sensors_[f.sensor_name];
    const double stamp = static_cast<double>(f.utime) * 1e-6;
    if (g.last_stamp > -1e299) longest_gap_s_ = std::max(longest_gap_s_, stamp - g.last_stamp);
    g.last_stamp = stamp;
    g.in_dropout = false;
  }
  for (auto& [name, g] : sensors_) {
    (void)name;
    if (!g.in_dropout && t - g.last_stamp > config_.dropout_gap_s) {
      g.in_dropout = true;
      ++dropouts_;
    }
    if (g.in_dropout) longest_gap_s_ = std::max(longest_gap_s_, t - g.last_stamp);
  }
  const auto w1 = std::chrono::steady_clock::now();
  PerceptionPose pose;
  if (!pose_(t, &pose)) {
    ++no_pose_;
    return;
  }
  const auto w2 = std::chrono::steady_clock::now();
  auto snap = pipeline_.update(t, pose.x, pose.y, pose.yaw, pose.ground, pose.have_feet ? &pose.feet : nullptr);
  auto terrain = std::make_shared<const elevation::HeightMapTerrain>(snap);
  {
    std::lock_guard<std::mutex> lock(snap_mutex_);
    published_.push_back({t, snap, terrain});
    // In lockstep the perception thread can run at most a release or two ahead of the MPC.
    while (published_.size() > 4) published_.pop_front();
  }
  const auto w3 = std::chrono::steady_clock::now();
  ++updates_;
  update_ms_.push_back(wallMs(w0, w1) + wallMs(w2, w3));  // fusion + processing, not the pose wait
  const auto coarse = pipeline_.coarseMap(*snap, static_cast<int64_t>(std::llround(t * 1e6)), seq_++);
  lcm_->publish(stride_lcm::channels::kHeightMap, &coarse);
  if (t - last_kept_ >= config_.keep_snapshot_every_s - 1e-9 && kept_.size() < kept_.capacity()) {
    kept_.push_back(snap);
    last_kept_ = t;
  }
}

std::shared_ptr<const elevation::HeightMapTerrain> PerceptionRuntime::terrainForPlanner(double t) {
  std::lock_guard<std::mutex> lock(snap_mutex_);
  const Published* use = nullptr;
  for (auto it = published_.rbegin(); it != published_.rend(); ++it) {
    if (!config_.lockstep || it->t <= t + 1e-9) {
      use = &*it;
      break;
    }
  }
  if (!use) return nullptr;
  map_age_ms_.push_back(1000.0 * (t - use->snapshot->map_time));
  return use->terrain;
}

std::shared_ptr<const elevation::TerrainSnapshot> PerceptionRuntime::newestSnapshot() const {
  std::lock_guard<std::mutex> lock(snap_mutex_);
  return published_.empty() ? nullptr : published_.back().snapshot;
}

MapAccuracy mapAccuracy(const elevation::TerrainSnapshot& s, const PerceptionRuntime::TruthFn& truth, double edge_step_m) {
  MapAccuracy a;
  // The truth once per cell centre (it may be a search over hundreds of boxes).
  std::vector<double> z(s.raw.size());
  for (int r = 0; r < s.rows; ++r)
    for (int c = 0; c < s.cols; ++c) z[s.index(r, c)] = truth(s.origin_x + c * s.resolution, s.origin_y + r * s.resolution);
  double se = 0.0, se_off = 0.0;
  for (int r = 0; r < s.rows; ++r) {
    for (int c = 0; c < s.cols; ++c) {
      const size_t i = s.index(r, c);
      if (!s.known[i]) continue;
      const double e = static_cast<double>(s.raw[i]) - z[i];
      se += e * e;
      ++a.cells;
      // Next to an edge: the truth changes within one cell (the cell's measurements mix levels).
      bool near_edge = r == 0 || c == 0 || r + 1 == s.rows || c + 1 == s.cols;
      for (int dr = -1; dr <= 1 && !near_edge; ++dr)
        for (int dc = -1; dc <= 1 && !near_edge; ++dc) near_edge = std::abs(z[s.index(r + dr, c + dc)] - z[i]) > edge_step_m;
      if (near_edge) continue;
      se_off += e * e;
      ++a.cells_off_edges;
      a.max_abs_off_edges_m = std::max(a.max_abs_off_edges_m, std::abs(e));
    }
  }
  a.rmse_m = a.cells ? std::sqrt(se / a.cells) : 0.0;
  a.rmse_off_edges_m = a.cells_off_edges ? std::sqrt(se_off / a.cells_off_edges) : 0.0;
  return a;
}

nlohmann::json PerceptionRuntime::summary(const TruthFn& truth) const {
  nlohmann::json j;
  j["perception_updates"] = updates_;
  j["perception_ms"] = percentiles(update_ms_);
  {
    std::lock_guard<std::mutex> lock(snap_mutex_);
    j["map_age_ms"] = percentiles(map_age_ms_);
    j["map_uses"] = map_age_ms_.size();
  }
  j["depth_frames_received"] = frames_received_.load();
  j["depth_frames_fused"] = frames_fused_.load();
  j["depth_frames_ignored_fault"] = frames_ignored_fault_.load();
  const PerceptionCounters& c = pipeline_.counters();
  j["depth_frames_rejected"] = {{"malformed", c.frames_rejected_malformed + frames_undecodable_.load()},
                                {"stale", c.frames_rejected_stale}};
  j["dropouts"] = dropouts_;
  j["longest_depth_gap_s"] = longest_gap_s_;
  j["watermark_timeouts"] = watermark_timeouts_;
  j["updates_without_pose"] = no_pose_;
  if (!config_.lockstep) j["depth_clock_offset_s"] = clock_offset_s_;
  j["map_vertical_offset_m"] = {{"last", pipeline_.verticalOffset()}, {"max_abs", pipeline_.maxAbsVerticalOffset()}};
  if (truth) {
    // Evaluation against the scene (never used by the runtime): each kept snapshot, and overall.
    double se = 0.0, se_off = 0.0, worst_off = 0.0, max_abs = 0.0;
    int64_t n = 0, n_off = 0;
    for (const auto& s : kept_) {
      const MapAccuracy a = mapAccuracy(*s, truth);
      se += a.rmse_m * a.rmse_m * a.cells;
      se_off += a.rmse_off_edges_m * a.rmse_off_edges_m * a.cells_off_edges;
      n += a.cells;
      n_off += a.cells_off_edges;
      worst_off = std::max(worst_off, a.rmse_off_edges_m);
      max_abs = std::max(max_abs, a.max_abs_off_edges_m);
    }
    j["map_check"] = {{"snapshots", kept_.size()},
                      {"cells", n},
                      {"rmse_m", n ? std::sqrt(se / n) : 0.0},
                      {"cells_off_edges", n_off},
                      {"rmse_off_edges_m", n_off ? std::sqrt(se_off / n_off) : 0.0},
                      {"worst_snapshot_rmse_off_edges_m", worst_off},
                      {"max_abs_error_off_edges_m", max_abs}};
  }
  return j;
}

}  // namespace stride::runtime
