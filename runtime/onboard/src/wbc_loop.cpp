#include "stride/runtime/wbc_loop.hpp"

#include <stride/runtime/periodic_task.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

namespace stride::runtime {
namespace {

void fnv(std::uint64_t* h, const void* data, size_t n) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < n; ++i) {
    *h ^= p[i];
    *h *= 0x100000001b3ull;
  }
}

}  // namespace

WbcLoop::WbcLoop(const WbcLoopOptions& options, Hal* hal, RuntimeClock* clock, wbc::WholeBodyController* wbc,
                 ReferenceSource* reference)
    : options_(options), hal_(hal), clock_(clock), wbc_(wbc), reference_(reference),
      timing_("wbc", static_cast<double>(options.period) * 1e-6, 16384),
      delay_estimator_(wbc::JointVector::Constant(wbc->gains().torque_limit)) {
  const double period_s = toSeconds(options_.period);
  const size_t expected = options_.duration_s > 0 ? static_cast<size_t>(options_.duration_s / period_s) + 16 : 400 * 600;
  stats_.exec_ms.reserve(expected);
  stats_.qp_iterations.reserve(expected);
  joint_speed_.reserve(expected);
}

void WbcLoop::toState(const SensorFrame& f, double t, wbc::WbcState* s) const {
  s->time = t;
  s->base_pos = wbc::Vec3(f.base_pos[0], f.base_pos[1], f.base_pos[2]);
  s->base_quat = Eigen::Quaterniond(f.base_quat[0], f.base_quat[1], f.base_quat[2], f.base_quat[3]);
  if (s->base_quat.squaredNorm() < 1e-12) s->base_quat = Eigen::Quaterniond::Identity();
  s->base_quat.normalize();
  s->base_lin_vel = wbc::Vec3(f.base_lin_vel[0], f.base_lin_vel[1], f.base_lin_vel[2]);
  s->base_ang_vel = wbc::Vec3(f.base_ang_vel[0], f.base_ang_vel[1], f.base_ang_vel[2]);
  for (int j = 0; j < wbc::kNumJoints; ++j) {
    s->q[j] = f.joint_pos[static_cast<size_t>(j)];
    s->qd[j] = f.joint_vel[static_cast<size_t>(j)];
  }
  s->foot_contact = f.foot_contact;
}

void WbcLoop::digest(const CommandFrame& c) {
  fnv(&stats_.command_digest, &c.state_seq, sizeof c.state_seq);
  fnv(&stats_.command_digest, c.tau_ff.data(), sizeof(double) * c.tau_ff.size());
}

void WbcLoop::writeDamping(std::int64_t state_seq) {
  cmd_.state_seq = state_seq;
  cmd_.mode = CommandFrame::Mode::Damping;
  cmd_.tau_ff.fill(0.0);
  cmd_.kp.fill(0.0);
  cmd_.kd.fill(options_.damping_kd);
  cmd_.q_des.fill(0.0);
  cmd_.qd_des.fill(0.0);
  delay_estimator_.recordCommand({});  // no torque evidence while damping
  hal_->write(cmd_);
  digest(cmd_);
  ++stats_.commands;
  ++stats_.damping_commands;
}

void WbcLoop::tick(const SensorFrame& frame, Nanos release, Nanos release_mono, bool fresh) {
  const double t = toSeconds(clock_->lockstep() ? frame.utime * 1000 : release);
  if (clock_->lockstep()) {
    // Lockstep joins wait for other threads' work due at this sim time: not the tick's own cost.
    for (const Join& j : joins_) j.task->waitForReleasesUpTo(release - j.latency);
    reference_->waitUntilReady(t);
  }
  const Nanos begin = monotonicNow();
  if (on_tick) on_tick(clock_->now());
  const bool commanding = options_.stop_commands_after_s < 0 || t < options_.stop_commands_after_s;
  double max_qd = 0;
  for (double v : frame.joint_vel) max_qd = std::max(max_qd, std::abs(v));
  if (joint_speed_.size() < joint_speed_.capacity()) joint_speed_.push_back({t, max_qd});

  if (!fresh && release - frame.received > options_.watchdog) {
    // Real time without fresh frames: damping, never torques computed on an old state.
    if (!in_watchdog_) ++stats_.watchdog_trips;
    in_watchdog_ = true;
    if (commanding) writeDamping(frame.seq);
  } else {
    in_watchdog_ = false;
    toState(frame, t, &state_);
    if (!feet_valid_) {
      // The measured feet once, for references that start from where the robot stands.
      const wbc::ControllerModel& model = wbc_->updateModel(state_);
      for (int leg = 0; leg < wbc::kNumLegs; ++leg) feet_[static_cast<size_t>(leg)] = model.footPosition(leg);
      feet_valid_ = true;
    }
    // Actuation delay: the command acts `delay` ticks from now, on the state predicted for then.
    int delay = 0;
    if (options_.delay_compensation == WbcLoopOptions::DelayCompensation::Fixed) {
      delay = options_.fixed_delay_ticks;
    } else if (options_.delay_compensation == WbcLoopOptions::DelayCompensation::Auto) {
      wbc::JointVector tau;
      for (int j = 0; j < wbc::kNumJoints; ++j) tau[j] = frame.joint_tau[static_cast<size_t>(j)];
      delay_estimator_.observe(tau, state_.q, state_.qd);
      if (delay_estimator_.bestLag() >= 0) delay = delay_estimator_.bestLag() - options_.baseline_lag_ticks;
    }
    delay = std::clamp(delay, 0, std::min(options_.max_compensated_ticks, wbc::DelayPredictor::kMaxTicks));
    stats_.actuation_delay_ticks = delay;
    stats_.max_actuation_delay_ticks = std::max(stats_.max_actuation_delay_ticks, delay);
    const double dt = toSeconds(options_.period);
    reference_->setPreview(delay * dt);
    reference_->sample(t, state_, feet_, &ref_);
    const wbc::WbcState* acted_on = &state_;
    if (delay > 0) {
      predicted_ = delay_predictor_.predict(state_, delay, dt);
      acted_on = &predicted_;
      ++stats_.delay_compensated_ticks;
    }
    const wbc::WbcOutput& out = wbc_->tick(*acted_on, ref_);
    delay_predictor_.record(out.qdd);
    if (stats_.qp_iterations.size() < stats_.qp_iterations.capacity()) stats_.qp_iterations.push_back(out.iterations);
    if (commanding) {
      cmd_.state_seq = frame.seq;
      cmd_.mode = CommandFrame::Mode::TorquePd;
      for (int j = 0; j < wbc::kNumJoints; ++j) {
        const size_t k = static_cast<size_t>(j);
        cmd_.tau_ff[k] = out.tau[j];
        cmd_.q_des[k] = out.q_des[j];
        cmd_.qd_des[k] = out.qd_des[j];
        cmd_.kp[k] = out.kp[j];
        cmd_.kd[k] = out.kd[j];
      }
      hal_->write(cmd_);
      digest(cmd_);
      ++stats_.commands;
      wbc::JointCommandRecord rec;
      rec.tau_ff = out.tau;
      rec.q_des = out.q_des;
      rec.qd_des = out.qd_des;
      rec.kp = out.kp;
      rec.kd = out.kd;
      rec.valid = true;
      delay_estimator_.recordCommand(rec);
    } else {
      delay_estimator_.recordCommand({});
    }
    // Tracking of the effective reference by the measured base.
    if (t >= options_.settle_s) {
      const double pe = (ref_.base_pos - state_.base_pos).norm();
      const double re = Eigen::AngleAxisd(ref_.base_quat.normalized() * state_.base_quat.conjugate()).angle() * 180.0 / M_PI;
      ++stats_.tracked_samples;
      stats_.pos_sq_sum += pe * pe;
      stats_.rot_sq_sum += re * re;
      stats_.pos_err_max = std::max(stats_.pos_err_max, pe);
      stats_.rot_err_max_deg = std::max(stats_.rot_err_max_deg, re);
    }
    stats_.max_speed_xy = std::max(stats_.max_speed_xy, state_.base_lin_vel.head<2>().norm());
  }
  const Nanos end = monotonicNow();
  const double exec_ms = static_cast<double>(end - begin) * 1e-6;
  if (stats_.exec_ms.size() < stats_.exec_ms.capacity()) stats_.exec_ms.push_back(exec_ms);
  TickSample s;
  s.tick = tick_index_++;
  s.release_ms = static_cast<double>(release_mono - start_mono_) * 1e-6;
  s.exec_ms = exec_ms;
  s.skipped = pending_skipped_;
  pending_skipped_ = 0;
  if (clock_->lockstep()) {
    // Lockstep: lateness is the wall latency from the frame's arrival to the tick's start.
    s.lateness_ms = static_cast<double>(begin - release_mono) * 1e-6;
    s.missed = (end - release_mono) > options_.period;
  } else {
    // Real time: the wake-up against the absolute release, and the deadline is the next release.
    s.lateness_ms = static_cast<double>(rt_wake_ - release) * 1e-6;
    s.missed = clock_->now() > release + options_.period;
  }
  s.plan_age_ms = reference_->planAgeMs(t);
  if (s.missed) ++stats_.deadline_misses;
  timing_.record(s);
  if (stats_.first_time_s < 0) stats_.first_time_s = t;
  stats_.last_time_s = t;
  ++stats_.ticks;
  ticks_.fetch_add(1, std::memory_order_relaxed);
}

void WbcLoop::run() {
  start_mono_ = monotonicNow();
  stats_.failed_solves = 0;
  SensorFrame frame;
  bool have_frame = false;
  // The same thread in both modes: SCHED_FIFO where permitted (in lockstep it only shortens the
  // handshake; the result does not depend on it). Memory is locked by the process (runOnboard).
  stats_.rt_priority = applyRealtimeScheduling("wbc", options_.rt_priority, options_.cpu).priority;
  rt_applied_.store(stats_.rt_priority);
  if (clock_->lockstep()) {
    auto* lockstep = static_cast<LockstepClock*>(clock_);
    Nanos wait = options_.startup_timeout;
    while (!stop_.load()) {
      const ReadStatus st = hal_->read(&frame, wait);
      if (st == ReadStatus::Stopped) break;
      if (st == ReadStatus::Timeout) break;  // the stream ended (or never started)
      have_frame = true;
      wait = options_.stream_end_timeout;
      const Nanos t = frame.utime * 1000;
      if (options_.duration_s > 0 && toSeconds(t) > options_.duration_s + 1e-9) break;
      const Nanos mono = monotonicNow();
      lockstep->advanceTo(t);
      tick(frame, t, mono, true);
      // The state at the duration is the sim's last one: answered, then done.
      if (options_.duration_s > 0 && toSeconds(t) >= options_.duration_s - 1e-9) break;
    }
  } else {
    // Real time: wait for the first frame, then run on absolute deadlines.
    while (!stop_.load() && !have_frame) {
      const ReadStatus st = hal_->read(&frame, options_.startup_timeout);
      if (st != ReadStatus::Fresh) break;
      have_frame = true;
    }
    Nanos release = clock_->now();
    while (have_frame && !stop_.load()) {
      if (!clock_->sleepUntil(release)) break;
      rt_wake_ = clock_->now();
      const Nanos mono = monotonicNow();
      SensorFrame newest;
      // The robot side ticks on its own grid: a frame due just after the release is waited for
      // (up to fresh_wait) rather than acting on the previous one.
      const bool fresh = hal_->read(&newest, options_.fresh_wait) == ReadStatus::Fresh;
      if (fresh) frame = newest;
      else ++stats_.stale_ticks;
      // The robot side went away: end (the run's duration may be the peer's to decide).
      if (!fresh && clock_->now() - frame.received > options_.stream_end_timeout) break;
      if (options_.duration_s > 0 && toSeconds(release) > options_.duration_s) break;
      tick(frame, release, mono, fresh);
      release += options_.period;
      const Nanos now = clock_->now();
      while (release <= now) {
        release += options_.period;
        ++stats_.overruns_skipped;
        ++pending_skipped_;  // reported with the next tick's sample
      }
    }
  }
  stats_.failed_solves = wbc_->failedSolves();
  stats_.fallbacks = wbc_->fallbacks();
  stats_.knee_guard_ticks = wbc_->kneeGuardTicks();
  stats_.joint_target_clamps = wbc_->jointTargetClamps();
  stats_.regain_events = wbc_->contacts().regainEvents();
  stats_.estimator_lag_ticks = delay_estimator_.bestLag();
  for (const auto& js : joint_speed_) {
    if (js.first >= stats_.last_time_s - 1.0) stats_.max_joint_speed_last_s = std::max(stats_.max_joint_speed_last_s, js.second);
  }
}

}  // namespace stride::runtime
