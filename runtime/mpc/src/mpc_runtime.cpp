#include "stride/runtime/mpc_runtime.hpp"

#include "stride/runtime/mpc_telemetry.hpp"

#include <cmath>

namespace stride::runtime {

// ---------------------------------------------------------------- StateHistory

StateHistory::StateHistory(size_t capacity) : ring_(std::max<size_t>(capacity, 16)) {}

void StateHistory::push(const wbc::WbcState& s, bool may_block) {
  {
    std::unique_lock<std::mutex> lock(mutex_, std::defer_lock);
    if (may_block) {
      lock.lock();
    } else if (!lock.try_lock()) {
      skipped_.fetch_add(1);
      return;
    }
    ring_[head_] = s;
    head_ = (head_ + 1) % ring_.size();
    count_ = std::min(count_ + 1, ring_.size());
    newest_ = s.time;
  }
  cv_.notify_all();
}

bool StateHistory::at(double t, wbc::WbcState* out) const {
  std::lock_guard<std::mutex> lock(mutex_);
  for (size_t k = 0; k < count_; ++k) {  // newest first
    const wbc::WbcState& s = ring_[(head_ + ring_.size() - 1 - k) % ring_.size()];
    if (s.time <= t + 1e-9) {
      *out = s;
      return true;
    }
  }
  return false;
}

bool StateHistory::latest(wbc::WbcState* out) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (count_ == 0) return false;
  *out = ring_[(head_ + ring_.size() - 1) % ring_.size()];
  return true;
}

bool StateHistory::waitFor(double t) {
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait(lock, [&] { return stopped_ || newest_ >= t - 1e-9; });
  return !stopped_;
}

void StateHistory::stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopped_ = true;
  }
  cv_.notify_all();
}

// ---------------------------------------------------------------- MpcRuntime

// Measurements for the in-solver updates. Lockstep: iteration i reads the state at the fixed sim
// time t_k + (i + 1) * period / (N + 2), rounded to the control tick (so it never reaches t_{k+1},
// which the WBC does not pass before this cycle ends). Real time: the newest state. Both stop
// refreshing after refresh_budget_fraction of the solve (real time: of its wall-time limit,
// lockstep: of its iterations): the last iterations converge onto a target that no longer moves,
// so a capped solve does not end on a target it has not caught up with.
class MpcRuntime::Updates final : public mpc::MeasurementSource {
 public:
  Updates(MpcRuntime* rt, double t_k, double refresh_until) : rt_(rt), t_k_(t_k), refresh_until_(refresh_until) {}
  bool measurementForIteration(int iteration, mpc::Measurement* m) override {
    wbc::WbcState s;
    if (!rt_->config_.lockstep && toSeconds(rt_->clock_->now()) > refresh_until_) return false;
    if (rt_->config_.lockstep) {
      const double T = rt_->period(), tick = 0.0025;
      const int N = rt_->config_.mpc.solver.max_iterations;
      // The same share of the solve as in real time, counted in iterations.
      if (iteration >= static_cast<int>(std::ceil(rt_->config_.refresh_budget_fraction * N))) return false;
      double t = t_k_ + (iteration + 1) * T / (N + 2);
      t = std::min(std::round(t / tick) * tick, t_k_ + T - tick);
      if (!rt_->history_->waitFor(t) || !rt_->history_->at(t, &s)) return false;
    } else if (!rt_->history_->latest(&s)) {
      return false;
    }
    *m = mpc::measure(s, rt_->robot_, rt_->controller_->model());
    return true;
  }

 private:
  MpcRuntime* rt_;
  double t_k_;
  double refresh_until_;
};

MpcRuntime::MpcRuntime(const MpcRuntimeConfig& config, const robot::RobotDescription& robot, mpc::MpcController* controller,
                       RuntimeClock* clock, StateHistory* history, PlanBuffer<mpc::MpcPlan>* plans, GoalFn goal,
                       TerrainFn terrain, CycleFn on_cycle)
    : config_(config),
      robot_(robot),
      controller_(controller),
      clock_(clock),
      history_(history),
      plans_(plans),
      goal_(std::move(goal)),
      terrain_(std::move(terrain)),
      on_cycle_(std::move(on_cycle)),
      done_through_(config.start_s) {
  if (!(config.rate_hz > 0.0)) throw std::invalid_argument("MpcRuntime: rate_hz must be > 0");
  records_.reserve(100000);
}

void MpcRuntime::release(Nanos t_k_ns) {
  const double t_k = toSeconds(t_k_ns);
  if (current_ && t_k < current_->t0 - 1e-9) {
    // A cold-start plan is pending (real time): it is the plan the next cycle builds on.
    ++pending_waits_;
    markDone(t_k + period());
    return;
  }
  const bool cold = !(current_ && current_->covers(t_k) && current_->covers(t_k + period()));
  const double t_next = t_k + (cold ? std::max(period(), config_.cold_start_lead_s) : period());
  mpc::CycleReport report;
  std::shared_ptr<const mpc::MpcPlan> plan;
  wbc::WbcState s;
  const bool have_state = (!config_.lockstep || history_->waitFor(t_k)) && history_->at(t_k, &s);
  const mpc::Measurement now = have_state ? mpc::measure(s, robot_, controller_->model()) : mpc::Measurement{};
  const mpc::UserGoal goal = have_state ? goal_(t_k) : mpc::UserGoal{};
  if (have_state && config_.stop_at_goal) {
    auto near = [&](const Eigen::Vector3d& p, double yaw, double dist, double angle) {
      return std::hypot(goal.x - p.x(), goal.y - p.y()) <= dist && std::abs(std::remainder(goal.yaw - yaw, 2.0 * M_PI)) <= angle;
    };
    if (at_goal_) {
      at_goal_ = near(now.com.position, now.com.euler.z(), config_.resume_distance_m, config_.resume_angle_rad);
    } else if (current_ && current_->covers(t_k)) {
      const planner::PlanSample end = current_->sample(current_->endTime());
      at_goal_ = near(end.base_position, end.base_euler.z(), config_.arrive_tolerance_m, config_.arrive_tolerance_rad) &&
                 near(now.com.position, now.com.euler.z(), config_.resume_distance_m, config_.resume_angle_rad);
      if (at_goal_) ++arrivals_;
    }
    if (at_goal_) {
      ++at_goal_cycles_;
      markDone(t_k + period());
      return;
    }
  }
  if (have_state) {
    bool forced = false;
    for (const ForcedSolverFailure& f : config_.forced_failures)
      forced |= t_k >= f.at_s - 1e-9 && t_k < f.at_s + f.cycles * period() - 1e-9;
    if (forced) {
      report.cycle = k_;
      report.t_next = t_next;
      report.reason = "forced solver failure (fault injection)";
    } else {
      // Real time: the solve returns its best iterate before the plan is due; lockstep: caps only.
      const double solve_start = toSeconds(clock_->now());
      const double wall_limit = config_.lockstep ? 0.0
                                                 : std::max(1e-3, std::min(t_next - solve_start - config_.deadline_margin_s,
                                                                           config_.solve_budget_fraction * (t_next - t_k)));
      controller_->setWallTimeLimit(wall_limit);
      Updates updates(this, t_k, solve_start + config_.refresh_budget_fraction * wall_limit);
      plan = controller_->cycle(k_, t_next, now, &updates, goal, terrain_(t_k), current_.get(), &report);
    }
    MpcCycleRecord rec;
    rec.forced = forced;
    rec.cold = cold;
    rec.t_next = t_next;
    rec.solve_ms = report.stats.solve_ms;
    rec.iterations = report.stats.iterations;
    rec.goal_clamped = report.goal_clamped;
    rec.foothold_keep_outs = report.foothold_keep_outs;
    rec.footholds_crossed = report.footholds_crossed;
    if (plan && !config_.lockstep && toSeconds(clock_->now()) > t_next) {
      rec.late = true;
      report.accepted = false;
      report.reason = "late: finished after the plan's start";
      plan.reset();
    }
    if (plan) {
      rec.accepted = true;
      plans_->publish(plan);
      current_ = plan;
    }
    records_.push_back(rec);
    if (on_cycle_) on_cycle_(report, plan.get());
    ++k_;
  }
  markDone(t_next);
}

void MpcRuntime::markDone(double t_next) {
  {
    std::lock_guard<std::mutex> lock(done_mutex_);
    done_through_ = std::max(done_through_, t_next);
  }
  done_cv_.notify_all();
}

MpcCounters MpcRuntime::counters(double end_time) const {
  MpcCounters c;
  c.pending_waits = pending_waits_;
  c.at_goal_cycles = at_goal_cycles_;
  c.arrivals = arrivals_;
  for (const MpcCycleRecord& r : records_) {
    if (r.t_next > end_time + 1e-9) continue;
    ++c.cycles;
    c.solve_ms.push_back(r.solve_ms);
    if (!r.forced && (r.iterations > 0 || r.solve_ms > 0.0)) (r.cold ? c.cold_solve_ms : c.refinement_solve_ms).push_back(r.solve_ms);
    c.iterations.push_back(r.iterations);
    if (r.goal_clamped) ++c.goal_clamped;
    c.foothold_keep_outs += r.foothold_keep_outs;
    if (r.foothold_keep_outs > 0) ++c.cycles_with_foothold_keep_outs;
    c.footholds_crossed += r.footholds_crossed;
    if (r.forced) ++c.forced_failures;
    if (r.cold) ++c.cold_starts;
    if (r.accepted) ++c.accepted;
    else ++c.fallbacks;
    if (r.late) ++c.late;
    else if (!r.accepted) ++c.failed;
  }
  return c;
}

void MpcRuntime::waitForPlansUpTo(double t) {
  if (!config_.lockstep) return;
  const double T = period();
  if (t < config_.start_s + T - 1e-9) return;
  const double required = config_.start_s + T * std::floor((t - config_.start_s) / T + 1e-9);
  std::unique_lock<std::mutex> lock(done_mutex_);
  done_cv_.wait(lock, [&] { return stopped_ || done_through_ >= required - 1e-9; });
}

void MpcRuntime::stop() {
  {
    std::lock_guard<std::mutex> lock(done_mutex_);
    stopped_ = true;
  }
  done_cv_.notify_all();
  history_->stop();
}

// ---------------------------------------------------------------- PlanReferenceSource

PlanReferenceSource::PlanReferenceSource(const robot::RobotDescription& robot, const planner::PlannerModel& model,
                                         const wbc::StandMotion& stand_up, PlanBuffer<mpc::MpcPlan>* plans,
                                         StateHistory* history, MpcRuntime* lockstep_barrier)
    : robot_(robot),
      model_(model),
      plans_(plans),
      history_(history),
      barrier_(lockstep_barrier),
      stand_up_(robot, stand_up),
      hold_(robot, [] {
        wbc::StandMotion m;
        m.stand_up_duration_s = 0.5;
        return m;
      }()) {}

void PlanReferenceSource::sample(double t, const wbc::WbcState& state, const wbc::FootArray& feet, wbc::WbcReference* ref) {
  sampleReference(t, state, feet, ref);
  if (tracking_) {
    std::array<Eigen::Vector3d, 4> now;
    const Eigen::Matrix3d R = state.base_quat.toRotationMatrix();
    for (int i = 0; i < 4; ++i)
      now[static_cast<size_t>(i)] = state.base_pos + R * robot_.footPositionBase(i, state.q.segment<3>(3 * i));
    tracking_->record(t, state, *ref, now, plan_in_force_);
  }
}

void PlanReferenceSource::sampleReference(double t, const wbc::WbcState& state, const wbc::FootArray& feet,
                                          wbc::WbcReference* ref) {
  history_->push(state, /*may_block=*/barrier_ != nullptr);  // real time: never wait on the WBC thread
  if (barrier_) barrier_->waitForPlansUpTo(t);  // normally done already in waitUntilReady()
  // With a preview (actuation delay) the plan in force at t is sampled where the command acts;
  // the plan that starts within the preview is not waited for (lockstep: it may not exist yet).
  const double ts = t + preview_s_;
  const mpc::MpcPlan* p = plans_->active(t);
  if (p && p->covers(t) && p->covers(ts)) {
    *ref = mpc::toReference(*p, ts, model_);
    plan_t0_ = p->t0;
    plan_in_force_ = had_plan_ = true;
    holding_ = false;
    return;
  }
  plan_in_force_ = false;
  if (!had_plan_) {
    if (!stand_up_.started()) stand_up_.start(t, state, feet);
    stand_up_.sample(ts, ref);
    return;
  }
  if (!holding_) {
    // The last plan ran out (every foot ends a plan in stance): stand where the robot is.
    wbc::FootArray now;
    const Eigen::Matrix3d R = state.base_quat.toRotationMatrix();
    for (int i = 0; i < wbc::kNumLegs; ++i)
      now[static_cast<size_t>(i)] = state.base_pos + R * robot_.footPositionBase(i, state.q.segment<3>(3 * i));
    hold_.start(t, state, now);
    holding_ = true;
    ++hold_events_;
  }
  hold_.sample(ts, ref);
}

}  // namespace stride::runtime
