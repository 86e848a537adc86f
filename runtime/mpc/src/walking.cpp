#include "stride/runtime/walking.hpp"

#include <stride/lmtr/mpc_adapter.hpp>
#include <stride/planner/robot_model.hpp>
#include <stride_lcm/channels.hpp>
#include <stride_lcm/goal_t.hpp>
#ifdef STRIDE_HAVE_PERCEPTION
#include <stride/runtime/scene_truth.hpp>
#endif

#include <lcm/lcm-cpp.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>

namespace stride::runtime {

namespace {
constexpr double kDeg = M_PI / 180.0;

template <typename T>
nlohmann::json percentiles(const std::vector<T>& v) {
  const Summary3 s = summarize(v);
  return {{"p50", s.p50}, {"p99", s.p99}, {"max", s.max}};
}

terrain::TerrainPtr terrainOf(const scenario::Scenario& s) {
  if (s.boxes.empty()) return std::make_shared<terrain::FlatTerrain>(0.0);
  std::vector<terrain::Box> boxes;
  for (const auto& b : s.boxes) {
    terrain::Box t;
    t.center = Eigen::Vector3d(b.center[0], b.center[1], b.center[2]);
    t.size = Eigen::Vector3d(b.size[0], b.size[1], b.size[2]);
    t.yaw = b.yaw_deg * kDeg;
    boxes.push_back(t);
  }
  return std::make_shared<terrain::BoxTerrain>(0.0, std::move(boxes));
}
}  // namespace

namespace {
planner::PlannerModel plannerModelFor(const robot::RobotDescription& robot, const GaitPreset& preset) {
  planner::PlannerModel m = planner::makePlannerModel(robot);
  // Only the range-of-motion rows use the nominal foot's height.
  for (auto& f : m.nominal_foot) f.z() += preset.range_of_motion_raise_m;
  m.nominal_height += preset.base_height_offset_m;
  return m;
}

// The gait preset with the options' overrides: rate, map parameters, goal speed.
GaitPreset presetFor(const WalkingOptions& options) {
  GaitPreset p = gaitPreset(options.scenario.gait, options.rate_hz > 0 ? options.rate_hz : options.scenario.mpc_hz.value_or(0.0));
  for (const auto& [name, value] : options.map_params) setMapParam(p, name, value);
  if (options.max_speed_mps > 0.0) p.max_speed_mps = options.max_speed_mps;
  return p;
}
}  // namespace

WalkingStack::WalkingStack(const WalkingOptions& options, const robot::RobotDescription& robot, RuntimeClock* clock)
    : options_(options),
      robot_(robot),
      clock_(clock),
      preset_(presetFor(options)),
      model_(plannerModelFor(robot, preset_)),
      terrain_(terrainOf(options.scenario)) {
  if (options_.scenario.gait == scenario::Gait::Stand) throw std::invalid_argument("WalkingStack: gait 'stand' plans nothing");
  // Regularize base height and attitude: without it plans sag the base by 10 cm and bend the
  // knees into the 80 N m torque limit (measured with stride_walk_debug).
  params_.w_base_height = preset_.w_base_height;
  params_.w_base_attitude = 10.0;
  // Shanks kept off risers and edges (swing_path.hpp): the walk down the 0.20 m step on the
  // true terrain reached from 4 of 4 starts with them, 2 of 4 without (lockstep, session 7).
  params_.shank_rows = true;
  params_.swing_path_max_vertical_acceleration = preset_.swing_max_vertical_acceleration;
  const int max_iterations = options_.max_iterations > 0 ? options_.max_iterations : preset_.max_iterations;
  if (max_iterations <= preset_.few_iterations) params_.duration_window = preset_.few_iterations_duration_window;
  for (const auto& [name, value] : preset_.planner_params) planner::setParam(params_, name, value);
  for (const auto& [name, value] : options_.planner_params) planner::setParam(params_, name, value);
  mpc::MpcConfig cfg;
  cfg.gait = preset_.gait;
  cfg.limits.max_distance = preset_.max_speed_mps * preset_.gait.horizon;
  cfg.solver.max_iterations = max_iterations;
  // Lockstep: iteration caps decide (determinism); the wall limit is only a guard against
  // pathological solves (after a fall some ran for 20-80 s), far above any normal one (< 1 s).
  // Real time: the MPC runtime sets each solve's limit from its deadline.
  cfg.solver.max_wall_time_s = 10.0;
  controller_ = std::make_unique<mpc::MpcController>(robot_, model_, params_, cfg, makeInitializer());
  MpcRuntimeConfig rc;
  rc.rate_hz = preset_.rate_hz;
  rc.start_s = options_.start_s;
  rc.lockstep = options_.lockstep;
  rc.cold_start_lead_s = options_.lockstep ? 0.0 : options_.cold_start_lead_s;
  rc.refresh_budget_fraction = preset_.refresh_budget_fraction;
  rc.stop_at_goal = options_.stop_at_goal;
  rc.mpc = cfg;
  for (const auto& f : options_.scenario.faults.solver_failures) rc.forced_failures.push_back({f.start_s, f.cycles});
  runtime_ = std::make_unique<MpcRuntime>(
      rc, robot_, controller_.get(), clock_, &history_, &plans_, [this](double t) { return goalAt(t); },
      [this](double t) { return terrainFor(t); }, [this](const mpc::CycleReport& r, const mpc::MpcPlan* p) { onCycle(r, p); });
  wbc::StandMotion stand_up;
  stand_up.stand_up_duration_s = std::min(1.0, 0.7 * options_.start_s);
  reference_ = std::make_unique<PlanReferenceSource>(robot_, model_, stand_up, &plans_, &history_,
                                                     options_.lockstep ? runtime_.get() : nullptr);
  tracking_ = std::make_unique<TrackingLog>(options_.scenario.duration_s + 5.0);
  reference_->setTrackingLog(tracking_.get());
  solver_rows_.reserve(200000);
  TaskOptions t;
  t.name = "mpc";
  t.period = fromSeconds(1.0 / preset_.rate_hz);
  t.first_release = fromSeconds(options_.start_s);
  t.rt_priority = options_.mpc_rt_priority;
  t.cpu = options_.mpc_cpu;
  task_ = std::make_unique<PeriodicTask>(t, clock_, [this](Nanos release) { runtime_->release(release); });
#ifdef STRIDE_HAVE_PERCEPTION
  if (options_.perception != WalkingOptions::Perception::Off) {
    PerceptionRuntimeConfig pc;
    pc.lockstep = options_.lockstep;
    pc.lcm_url = options_.lcm_url;
    if (!options_.lockstep) pc.now_s = [this] { return toSeconds(clock_->now()); };
    pc.ignore_depth_from_s = options_.depth_ignore_from_s;
    pc.ignore_depth_for_s = options_.depth_ignore_for_s;
    // Planner heights from the filled map. The foot-sphere resting height
    // (process.foot_radius_m = robot_.footRadius()) is available; on step_up_0.20 it did not get
    // the trot up the step (the swing still caught on the riser) and is left off.
    // Swings keep above the map widened by the foot and 1 cm (the planner's swing path rows).
    pc.pipeline.process.clearance_radius_m = robot_.footRadius() + planner::PlannerParams{}.swing_path_margin;
    pc.pipeline.process.shadow_fill_radius_m = preset_.map_shadow_fill_radius_m;
    pc.pipeline.process.smooth_sigma_m = preset_.foothold_slope_sigma_m;
    pc.pipeline.process.slope_cost_power = preset_.foothold_slope_power;
    pc.pipeline.process.slope_cost_weight = preset_.foothold_slope_weight;
    pc.pipeline.process.riser_cost_weight = preset_.foothold_riser_cost_weight;
    pc.pipeline.process.riser_cost_falloff = preset_.foothold_riser_cost_falloff;
    auto pose = [this](double at, PerceptionPose* p) {
      wbc::WbcState s;
      if (options_.lockstep && !history_.waitFor(at)) return false;
      if (!history_.at(at, &s) && !history_.latest(&s)) return false;
      const Eigen::Matrix3d R = s.base_quat.toRotationMatrix();
      p->x = s.base_pos.x();
      p->y = s.base_pos.y();
      p->yaw = std::atan2(R(1, 0), R(0, 0));
      // Ground under the stance feet (all feet when none is in contact).
      double sum = 0.0, lowest = 1e300;
      int n = 0;
      for (int i = 0; i < 4; ++i) {
        const Eigen::Vector3d foot = s.base_pos + R * robot_.footPositionBase(i, s.q.segment<3>(3 * i));
        const double z = foot.z() - robot_.footRadius();
        p->feet[static_cast<size_t>(i)] = {foot.x(), foot.y(), z, s.foot_contact[static_cast<size_t>(i)]};
        lowest = std::min(lowest, z);
        if (s.foot_contact[static_cast<size_t>(i)]) {
          sum += z;
          ++n;
        }
      }
      p->ground = n > 0 ? sum / n : lowest;
      p->have_feet = true;
      return true;
    };
    perception_ = std::make_unique<PerceptionRuntime>(pc, pose);
    planned_footholds_.reserve(100000);
    TaskOptions pt;
    pt.name = "perception";
    pt.period = fromSeconds(1.0 / 6.0);
    // 10 ms after the sensors' 6 Hz capture ticks (the simulator's front camera at tick
    // ceil(400 k / 6), the rear one a tick later), so each release fuses the frames of its cycle.
    pt.first_release = fromSeconds(0.01);
    pt.rt_priority = options_.perception_rt_priority;
    pt.cpu = options_.perception_cpu;
    perception_task_ = std::make_unique<PeriodicTask>(pt, clock_, [this](Nanos r) { perception_->release(toSeconds(r)); });
  }
#endif
  lcm_ = std::make_unique<lcm::LCM>(options_.lcm_url);
  if (!lcm_->good()) throw std::runtime_error("WalkingStack: LCM init failed for " + options_.lcm_url);
}

WalkingStack::~WalkingStack() { stop(); }

std::unique_ptr<mpc::CycleInitializer> WalkingStack::makeInitializer() const {
  if (options_.scenario.gait != scenario::Gait::Lmtr) {
    mpc::HeuristicGuessOptions h;
    h.hind_step_clearance = preset_.hind_step_clearance;
    h.clearance.riser_margin = preset_.hind_riser_margin_m;
    h.clearance.edge_margin = preset_.hind_edge_margin_m;
    return std::make_unique<mpc::RecedingHeuristic>(h);
  }
  const bool terrain = !options_.scenario.boxes.empty();
  const std::string path = lmtrModelPath();
  // fromFile throws with the path and the reason (missing, wrong version, wrong dimensions).
  return std::make_unique<lmtr::LmtrCycleInitializer>(
      lmtr::LmtrInitializer::fromFile(path, terrain ? lmtr::TaskKind::kTerrain : lmtr::TaskKind::kFlat));
}

std::string WalkingStack::lmtrModelPath() const {
  if (!options_.lmtr_model.empty()) return options_.lmtr_model;
  return defaultLmtrModelPath(!options_.scenario.boxes.empty());
}

// Flat: v2 (11520 expert pairs; models/README.md, session 15), with the LMTR preset's leg_reach.
std::string defaultLmtrModelPath(bool terrain) {
  if (const char* env = std::getenv(terrain ? "STRIDE_LMTR_TERRAIN_MODEL" : "STRIDE_LMTR_MODEL")) return env;
  return std::string(STRIDE_MODELS_DIR) + (terrain ? "/lmtr_terrain_v1.lmtr" : "/lmtr_flat_v2.lmtr");
}

mpc::UserGoal WalkingStack::goalAt(double t) {
  {
    std::lock_guard<std::mutex> lock(goal_mutex_);
    if (have_lcm_goal_) return lcm_goal_;
  }
  const auto g = scenario::goalAt(options_.scenario, t);
  if (g) return mpc::UserGoal{g->x, g->y, g->yaw_deg * kDeg};
  // No goal: stay where the scenario starts.
  return mpc::UserGoal{options_.scenario.start.x, options_.scenario.start.y, options_.scenario.start.yaw_deg * kDeg};
}

void WalkingStack::addTiming(TimingPublisher* publisher) {
  ThreadTimingInfo info;
  info.recorder = &task_->timing();
  info.rt_priority = task_->rtPriorityApplied();
  info.rt_priority_live = task_->rtPriorityFlag();
  info.cpu = options_.mpc_cpu;
  publisher->add(info);
#ifdef STRIDE_HAVE_PERCEPTION
  if (perception_task_) {
    ThreadTimingInfo p;
    p.recorder = &perception_task_->timing();
    p.rt_priority = perception_task_->rtPriorityApplied();
    p.rt_priority_live = perception_task_->rtPriorityFlag();
    p.cpu = options_.perception_cpu;
    publisher->add(p);
  }
#endif
}

terrain::TerrainPtr WalkingStack::terrainFor(double t) {
#ifdef STRIDE_HAVE_PERCEPTION
  if (perception_ && perception_decided_ >= 0) {
    // Lockstep: the map of the newest perception release at or before t, whatever the speed.
    if (options_.lockstep) perception_task_->waitForReleasesUpTo(fromSeconds(t));
    if (perception_decided_ == 0) {
      const bool have_depth = perception_->framesFused() > 0;
      perception_decided_ = options_.perception == WalkingOptions::Perception::On || have_depth ? 1 : -1;
      if (perception_decided_ < 0)
        std::fprintf(stderr, "stride_onboard: no depth frames by the first MPC cycle (t = %.3f s): planning on the scenario's terrain\n", t);
    }
    if (perception_decided_ > 0) {
      if (auto map = perception_->terrainForPlanner(t)) return map;
      static const terrain::TerrainPtr kNoMapYet = std::make_shared<terrain::FlatTerrain>(0.0);
      return kNoMapYet;
    }
  }
#endif
  (void)t;
  return terrain_;
}

void WalkingStack::start() {
#ifdef STRIDE_HAVE_PERCEPTION
  if (perception_) {
    // Real time: LCM's receive thread for depth one step above the perception thread.
    ScopedRealtimePriority rx(options_.lockstep ? 0 : options_.perception_rt_priority + 1);
    perception_->start();
    perception_task_->start();
  }
#endif
  task_->start();
  lcm_thread_ = std::thread([this] { lcmLoop(); });
}

void WalkingStack::lcmLoop() {
  struct Handler {
    WalkingStack* w;
    void onGoal(const lcm::ReceiveBuffer*, const std::string&, const stride_lcm::goal_t* g) {
      if (!std::isfinite(g->x) || !std::isfinite(g->y) || !std::isfinite(g->yaw)) {
        ++w->goals_rejected_;
        return;
      }
      std::lock_guard<std::mutex> lock(w->goal_mutex_);
      w->lcm_goal_ = mpc::UserGoal{g->x, g->y, g->yaw};
      w->have_lcm_goal_ = true;
      ++w->goals_received_;
    }
  } h{this};
  lcm::Subscription* sub = lcm_->subscribe(stride_lcm::channels::kGoal, &Handler::onGoal, &h);
  while (!lcm_stop_.load()) lcm_->handleTimeout(50);
  lcm_->unsubscribe(sub);
}

void WalkingStack::onCycle(const mpc::CycleReport& r, const mpc::MpcPlan* plan) {
  // The first rejections tell why a run goes wrong; later ones are counted in the summary.
  if (!plan && reasons_printed_ < 5) {
    ++reasons_printed_;
    std::fprintf(stderr, "stride_onboard: MPC cycle %lld rejected: %s\n", static_cast<long long>(r.cycle), r.reason.c_str());
  }
  const int64_t utime = static_cast<int64_t>(std::llround(r.t_next * 1e6));
  const auto stats = toSolverStatsMessage(r, controller_->initializer().name(), utime, telemetry_seq_);
  lcm_->publish(stride_lcm::channels::kSolverStats, &stats);
  if (plan) {
    const auto pm = toPlanMessage(*plan, 0.05, utime, telemetry_seq_);
    lcm_->publish(stride_lcm::channels::kPlan, &pm);
  }
  ++telemetry_seq_;
#ifdef STRIDE_HAVE_PERCEPTION
  // Footholds the robot lands on before the next plan can change them (for the edge check).
  if (plan && planned_footholds_.size() + 8 < planned_footholds_.capacity()) {
    const double T = runtime_->period();
    for (int i = 0; i < 4; ++i) {
      const planner::FootSchedule fs = plan->solution.schedule(i);
      if (fs.touchdown >= 0.0 && fs.touchdown < T) planned_footholds_.push_back({fs.stance2.x(), fs.stance2.y()});
      if (fs.starts_in_swing && fs.window_start >= 0.0 && fs.window_start < T)
        planned_footholds_.push_back({fs.stance1.x(), fs.stance1.y()});
    }
  }
#endif
  if (!options_.cycle_csv.empty()) {
    // How far the in-solver refreshes moved the initial-state target during the solve.
    const double moved_pos = (r.last_target.position - r.first_target.position).norm();
    const double moved_vel = (r.last_target.linear_velocity - r.first_target.linear_velocity).norm();
    char row[768];
    std::snprintf(row, sizeof row, "%lld,%.4f,%d,%d,%d,%.2f,%.2f,%.4g,%s,%d,%.4g,%s,%d,%.4g,%.4g,\"%s\",\"%s\",\"%s\"",
                  static_cast<long long>(r.cycle), r.t_next, r.accepted ? 1 : 0, r.stats.iterations,
                  r.stats.returned_iteration, r.init_ms, r.stats.solve_ms, r.guess_inf_pr, r.guess_worst_group.c_str(),
                  r.guess_from_rejected ? 1 : 0,
                  r.stats.final_inf_pr, r.stats.worst_group.c_str(), r.target_updates, moved_pos, moved_vel,
                  r.stats.status.c_str(), r.reason.c_str(), r.guess_worst_detail.c_str());
    std::string line(row);
    // Each foot's next touchdown in the plan (s after t_next, world position); empty when the
    // cycle was rejected or the foot does not land within the horizon.
    for (int i = 0; i < 4; ++i) {
      char cell[128] = ",,,,";
      if (plan) {
        const planner::FootSchedule fs = plan->solution.schedule(i);
        const bool landing = fs.starts_in_swing && fs.window_start >= 0.0;
        const double t_td = landing ? fs.window_start : fs.touchdown;
        const auto& p = landing ? fs.stance1 : fs.stance2;
        if (t_td >= 0.0 && t_td < plan->solution.horizon())
          std::snprintf(cell, sizeof cell, ",%.3f,%.4f,%.4f,%.4f", t_td, p.x(), p.y(), p.z());
      }
      line += cell;
    }
    cycle_rows_.push_back(std::move(line));
  }
  for (size_t i = 0; i < r.stats.per_iteration.size(); ++i)
    solver_rows_.push_back({static_cast<double>(r.cycle), static_cast<double>(i), r.stats.per_iteration[i].cost,
                            r.stats.per_iteration[i].inf_pr});
}

void WalkingStack::stop() {
  if (stopped_) return;
  stopped_ = true;
  runtime_->stop();
#ifdef STRIDE_HAVE_PERCEPTION
  if (perception_) {
    perception_->stop();
    perception_task_->stopAndJoin();
  }
#endif
  if (task_) task_->stopAndJoin();
  lcm_stop_ = true;
  if (lcm_thread_.joinable()) lcm_thread_.join();
  plans_.collectGarbage();
  if (!options_.tracking_csv.empty()) tracking_->writeCsv(options_.tracking_csv);
  if (!options_.solver_csv.empty()) {
    std::ofstream out(options_.solver_csv);
    out << "cycle,iteration,cost,inf_pr\n";
    for (const auto& row : solver_rows_) out << row[0] << "," << row[1] << "," << row[2] << "," << row[3] << "\n";
  }
  if (!options_.cycle_csv.empty()) {
    std::ofstream out(options_.cycle_csv);
    out << "cycle,t_next,accepted,iterations,returned_iteration,init_ms,solve_ms,guess_inf_pr,guess_worst_group,guess_from_rejected,"
           "final_inf_pr,worst_group,target_updates,target_moved_m,target_moved_mps,status,reason,guess_worst";
    for (const char* foot : {"LF", "RF", "LH", "RH"})
      out << ",td_" << foot << "_t,td_" << foot << "_x,td_" << foot << "_y,td_" << foot << "_z";
    out << "\n";
    for (const auto& row : cycle_rows_) out << row << "\n";
  }
}

nlohmann::json WalkingStack::summary() const {
  wbc::WbcState last;
  const double end_time = history_.latest(&last) ? last.time : 0.0;
  const MpcCounters c = runtime_->counters(end_time);
  nlohmann::json j;
  j["mpc_hz"] = preset_.rate_hz;
  j["horizon_s"] = preset_.gait.horizon;
  j["max_iterations"] = controller_->config().solver.max_iterations;
  j["planner_duration_window_s"] = params_.duration_window;
  j["goal_speed_limit_mps"] = preset_.max_speed_mps;
  j["initializer"] = controller_->initializer().name();
  if (options_.scenario.gait == scenario::Gait::Lmtr) j["lmtr_model"] = lmtrModelPath();
  j["leg_reach"] = params_.leg_reach;
  j["replans"] = c.accepted;
  j["mpc_cycles"] = c.cycles;
  j["mpc_failed_solves"] = c.failed;
  j["mpc_late_solves"] = c.late;
  j["mpc_fallbacks"] = c.fallbacks;
  j["goal_clamped_cycles"] = c.goal_clamped;
  j["mpc_forced_failures"] = c.forced_failures;
  j["mpc_cold_starts"] = c.cold_starts;
  j["mpc_pending_waits"] = c.pending_waits;
  j["mpc_at_goal_cycles"] = c.at_goal_cycles;
  j["goal_arrivals"] = c.arrivals;
  j["foothold_keep_outs"] = c.foothold_keep_outs;  // rows placed over all cycles (0: off, or no edge near)
  j["cycles_with_foothold_keep_outs"] = c.cycles_with_foothold_keep_outs;
  j["footholds_crossed"] = c.footholds_crossed;  // guessed steps in place moved past an edge ahead
  j["solve_ms"] = percentiles(c.solve_ms);
  j["refinement_solve_ms"] = percentiles(c.refinement_solve_ms);
  j["cold_solve_ms"] = percentiles(c.cold_solve_ms);
  j["iterations"] = percentiles(c.iterations);
  j["hold_events"] = reference_->holdEvents();
  j["state_history_skipped"] = history_.skipped();
  j["goals_received"] = goals_received_;
  j["goals_rejected"] = goals_rejected_;
  j["terrain"] = terrain_->describe();
#ifdef STRIDE_HAVE_PERCEPTION
  j["perception"] = !perception_ ? "off" : perception_decided_ > 0 ? "on" : perception_decided_ < 0 ? "off (no depth by the first MPC cycle)" : "undecided (no MPC cycle)";
  if (perception_) {
    // Evaluation against the scene's true boxes (never planned on): map accuracy, and how far
    // the footholds landed from true edges.
    const SceneTruth truth(options_.scenario.boxes);
    j.update(perception_->summary([&truth](double x, double y) { return truth.height(x, y); }));
    if (const auto snap = perception_->newestSnapshot()) j["terrain"] = elevation::HeightMapTerrain(snap).describe();
    double closest = 1e9;
    for (const auto& f : planned_footholds_) closest = std::min(closest, truth.distanceToEdge(f[0], f[1]));
    j["planned_footholds"] = planned_footholds_.size();
    j["min_planned_foothold_edge_distance_m"] = planned_footholds_.empty() ? nlohmann::json(nullptr) : nlohmann::json(closest);
    // Executed: the measured feet in mid-stance (as test_walk_gait reads them from the CSV).
    const std::vector<Eigen::Vector3d> executed = tracking_->midStanceFeet();
    double closest_executed = 1e300;
    for (const auto& f : executed) closest_executed = std::min(closest_executed, truth.distanceToEdge(f.x(), f.y()));
    j["executed_footholds"] = executed.size();
    j["min_executed_foothold_edge_distance_m"] = executed.empty() ? nlohmann::json(nullptr) : nlohmann::json(closest_executed);
  }
#endif
  return j;
}

}  // namespace stride::runtime
