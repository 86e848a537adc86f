#pragma once
// The WBC thread: each release reads the newest sensor frame from the HAL, samples the
// reference at the frame's time, runs one whole-body QP and writes the command answering it.
//   lockstep   released by each new state (its utime advances the LockstepClock)
//   real time  absolute 2.5 ms deadlines on the steady clock, newest frame polled; no fresh
//              frame within the watchdog -> damping command
// No allocation and no logging inside the loop; timing goes to a TimingRecorder.

#include <stride/runtime/clock.hpp>
#include <stride/runtime/hal.hpp>
#include <stride/runtime/periodic_task.hpp>
#include <stride/runtime/timing_recorder.hpp>
#include <stride/wbc/actuation_delay.hpp>
#include <stride/wbc/stand_reference.hpp>
#include <stride/wbc/whole_body_controller.hpp>

#include <atomic>
#include <cstdint>
#include <functional>
#include <limits>
#include <utility>
#include <vector>

namespace stride::runtime {

// Where the WBC gets its reference: a stand posture / scripted motion now, the MPC's plan next.
// Called on the WBC thread; must not allocate or block. `state` is the measured state, `feet`
// the measured foot positions (world) at the first tick.
class ReferenceSource {
 public:
  virtual ~ReferenceSource() = default;
  virtual void sample(double t, const wbc::WbcState& state, const wbc::FootArray& feet, wbc::WbcReference* ref) = 0;
  // Lockstep only, before the tick is timed: block until the reference for time t is decided
  // (the MPC's plan due at t). Real time never calls it.
  virtual void waitUntilReady(double /*t*/) {}
  // Age (ms) of the plan the last sample() used, NaN without a plan.
  virtual double planAgeMs(double /*t*/) const { return std::numeric_limits<double>::quiet_NaN(); }
  // Actuation-delay compensation: sample() gives the reference this long after t (the command
  // acts then), while `state` stays the measurement of time t.
  void setPreview(double seconds) { preview_s_ = seconds; }

 protected:
  double preview_s_ = 0.0;
};

class StandReferenceSource final : public ReferenceSource {
 public:
  StandReferenceSource(const robot::RobotDescription& d, const wbc::StandMotion& m) : ref_(d, m) {}
  void sample(double t, const wbc::WbcState& state, const wbc::FootArray& feet, wbc::WbcReference* ref) override {
    if (!ref_.started()) ref_.start(t, state, feet);
    ref_.sample(t + preview_s_, ref);
  }
  const wbc::StandReference& reference() const { return ref_; }

 private:
  wbc::StandReference ref_;
};

struct WbcLoopOptions {
  Nanos period = 2500000;
  double duration_s = 0.0;           // stop after this runtime time (0: until the stream ends)
  Nanos startup_timeout = 30 * kNanosPerSecond;  // wall wait for the first frame
  Nanos stream_end_timeout = 2 * kNanosPerSecond;  // no frame this long after one -> end of the run
  Nanos watchdog = 10000000;         // real time: no fresh frame this long -> damping commands
  Nanos fresh_wait = 1000000;        // real time: wait this long after a release for a new frame
  double stop_commands_after_s = -1; // fault injection: stop writing commands from this time
  double damping_kd = 3.0;           // N m s / rad of the damping command
  double settle_s = 2.0;             // tracking errors are accumulated from this time on
  int rt_priority = 80;              // SCHED_FIFO where permitted (0: leave the default policy)
  int cpu = -1;                      // affinity, -1: none
  // Actuation delay (commands acting later than the state they answer): estimated from the
  // applied torques the robot side reports (auto), or fixed; the WBC then acts on the state
  // predicted for when its command acts. baseline_lag_ticks: the estimator's lag without delay
  // (a command answering state n is applied in the step after it, reported with state n + 1).
  enum class DelayCompensation { Off, Auto, Fixed };
  DelayCompensation delay_compensation = DelayCompensation::Auto;
  int fixed_delay_ticks = 0;
  int baseline_lag_ticks = 1;
  int max_compensated_ticks = 16;    // 40 ms; a larger estimate is compensated only this far
};

// What the loop measured, for the run report (filled on the WBC thread, read after join).
struct WbcLoopStats {
  std::int64_t ticks = 0;
  std::int64_t commands = 0;
  std::int64_t damping_commands = 0;
  std::int64_t deadline_misses = 0;   // exec > period (lockstep) or finished after the next release
  std::int64_t overruns_skipped = 0;
  std::int64_t stale_ticks = 0;       // real time: released without a fresh frame
  std::int64_t watchdog_trips = 0;    // real time: entered damping for lack of frames
  std::int64_t failed_solves = 0, fallbacks = 0, regain_events = 0;
  std::int64_t knee_guard_ticks = 0;  // ticks with a knee near straight (the WBC's knee guard active)
  std::int64_t joint_target_clamps = 0;  // ticks with a joint target held inside the URDF range or speed
  std::vector<double> exec_ms;        // per tick (reserved up front)
  std::vector<int> qp_iterations;
  double first_time_s = -1, last_time_s = 0;
  // Tracking of the reference by the measured base, after settle_s.
  std::int64_t tracked_samples = 0;
  double pos_sq_sum = 0, rot_sq_sum = 0, pos_err_max = 0, rot_err_max_deg = 0;
  double max_speed_xy = 0;
  double max_joint_speed_last_s = 0;   // over the last second of the run
  bool rt_priority = false;           // SCHED_FIFO applied to the WBC thread (memory locking: runOnboard)
  int actuation_delay_ticks = 0;      // compensated delay at the end of the run (estimated or fixed)
  int estimator_lag_ticks = -1;       // the estimator's lag at the end (-1: no clear estimate)
  int max_actuation_delay_ticks = 0;  // largest compensated during the run
  std::int64_t delay_compensated_ticks = 0;  // ticks run on a predicted state
  std::uint64_t command_digest = 0xcbf29ce484222325ull;  // FNV-1a over the commands sent
};

class WbcLoop {
 public:
  WbcLoop(const WbcLoopOptions& options, Hal* hal, RuntimeClock* clock, wbc::WholeBodyController* wbc,
          ReferenceSource* reference);
  // Runs on the calling thread until the duration, the end of the stream or stop().
  void run();
  void stop() { stop_.store(true); }
  const WbcLoopStats& stats() const { return stats_; }
  TimingRecorder& timing() { return timing_; }
  // Set once the loop runs (SCHED_FIFO applied to its thread), for the timing telemetry.
  const std::atomic<bool>* rtPriorityFlag() const { return &rt_applied_; }
  std::int64_t ticks() const { return ticks_.load(); }
  // Called at the start of each tick with the runtime time (lockstep: after the clock advanced
  // and the joins below): e.g. to hand the newest state to the MPC's input buffer.
  std::function<void(Nanos)> on_tick;
  // Lockstep: before the tick at time t, wait until `task` finished every release at or before
  // t - latency (the MPC with latency = one period: a plan started at tick k is used from k + 1).
  void addLockstepJoin(PeriodicTask* task, Nanos latency) { joins_.push_back({task, latency}); }

 private:
  void tick(const SensorFrame& frame, Nanos release, Nanos release_mono, bool fresh);
  void toState(const SensorFrame& f, double t, wbc::WbcState* s) const;
  void writeDamping(std::int64_t state_seq);
  void digest(const CommandFrame& c);

  WbcLoopOptions options_;
  Hal* hal_;
  RuntimeClock* clock_;
  wbc::WholeBodyController* wbc_;
  ReferenceSource* reference_;
  TimingRecorder timing_;
  WbcLoopStats stats_;
  std::atomic<bool> stop_{false};
  std::atomic<std::int64_t> ticks_{0};
  std::atomic<bool> rt_applied_{false};
  wbc::WbcState state_;
  wbc::WbcState predicted_;
  wbc::WbcReference ref_;
  wbc::ActuationDelayEstimator delay_estimator_;
  wbc::DelayPredictor delay_predictor_;
  CommandFrame cmd_;
  std::int64_t tick_index_ = 0;
  struct Join {
    PeriodicTask* task;
    Nanos latency;
  };
  std::vector<Join> joins_;
  bool in_watchdog_ = false;
  bool feet_valid_ = false;
  wbc::FootArray feet_ = wbc::zeroFeet();
  std::vector<std::pair<double, double>> joint_speed_;  // (t, max |qd|) per tick, reserved
  Nanos start_mono_ = 0;
  Nanos rt_wake_ = 0;           // real time: runtime time the thread woke for this release
  std::int32_t pending_skipped_ = 0;
};

}  // namespace stride::runtime
