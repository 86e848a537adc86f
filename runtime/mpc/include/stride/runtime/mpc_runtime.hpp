#pragma once
// The MPC thread's side of the runtime, and how the 400 Hz WBC thread uses its plans.
//
//   StateHistory        the WBC thread records every measured state; the MPC reads the state of a
//                       given time (lockstep: exactly that tick, waiting for it; real time: newest)
//   MpcRuntime          release(t_k) at rate f plans the segment starting at t_{k+1} = t_k + 1/f:
//                       its iteration i reads the state at t_k + (i+1) dt_i (lockstep), so the plan
//                       depends on sim time alone; accepted plans go into the PlanBuffer, failed or
//                       late ones are counted as fallbacks (the previous plan stays in force)
//   PlanReferenceSource samples the active plan at each WBC tick; with no plan in force it stands
//                       (before the first plan: the stand-up; after the last plan ran out: hold its end)
//
// Lockstep determinism: the WBC tick at t_{k+1} waits until cycle k has finished, so every run of
// a scenario executes the same plans at the same ticks, however fast this machine is.

#include <stride/mpc/mpc_controller.hpp>
#include <stride/runtime/clock.hpp>
#include <stride/runtime/plan_buffer.hpp>
#include <stride/runtime/wbc_loop.hpp>
#include <stride/wbc/stand_reference.hpp>

#include <atomic>
#include <condition_variable>
#include <functional>
#include <limits>
#include <mutex>
#include <vector>

namespace stride::runtime {

class StateHistory {
 public:
  explicit StateHistory(size_t capacity = 4096);
  // WBC thread: one call per tick, times increasing. No allocation. may_block = false (real
  // time) never waits for the lock: if a reader holds it, this tick is not recorded (counted).
  void push(const wbc::WbcState& state, bool may_block = true);
  int64_t skipped() const { return skipped_.load(); }
  // Newest state with time <= t (false if none). Any thread.
  bool at(double t, wbc::WbcState* out) const;
  bool latest(wbc::WbcState* out) const;
  // Blocks until a state with time >= t was pushed, or stop(). False when stopped.
  bool waitFor(double t);
  void stop();

 private:
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<wbc::WbcState> ring_;
  size_t head_ = 0, count_ = 0;
  double newest_ = -1e300;
  bool stopped_ = false;
  std::atomic<int64_t> skipped_{0};
};

// Fault injection: the cycles released in [at_s, at_s + cycles / f) skip the solve and count as
// failed ("forced"), so the runtime's fallback (the previous plan, then standing) is exercised.
struct ForcedSolverFailure {
  double at_s = 0.0;
  int cycles = 1;
};

struct MpcRuntimeConfig {
  double rate_hz = 10.0;
  double start_s = 1.5;        // first release (after the stand-up); its plan starts at start_s + 1/f
  bool lockstep = true;
  // A plan made from rest (no plan in force: the first one, or after the last ran out) needs the
  // cold solve's many iterations. In real time it starts this long after its release, so the
  // solve can finish before the plan's start; while it is pending the MPC releases wait.
  // <= 1/f (lockstep): one period, like every other cycle.
  double cold_start_lead_s = 0.0;
  // Real time: each solve stops (best iterate) this long before its plan's start (Ipopt checks
  // the wall time once per iteration, so the margin covers one iteration and the plan's checks).
  double deadline_margin_s = 0.012;
  // Real time: a solve also stops after this share of the time to its plan's start. The MPC runs
  // under SCHED_FIFO; computing through whole periods trips the kernel's RT throttling (95% of
  // each second by default), which then stalls every RT thread, the WBC included (seen here:
  // WBC ticks of 12-32 ms, "sched: RT throttling activated").
  double solve_budget_fraction = 0.6;
  // In-solver target refreshes stop after this share of the solve (real time: of its wall-time
  // limit; lockstep: of its iterations): capped solves had ended 1.2-4x over the initial-state
  // limit on a target still moving.
  double refresh_budget_fraction = 0.7;
  mpc::MpcConfig mpc;
  std::vector<ForcedSolverFailure> forced_failures;
  // At the goal the robot stops: once the plan in force ends within the arrival tolerance and the
  // robot is near it, cycles stop replanning (the plan ends in stance and the WBC holds); they
  // resume, from rest, when the goal is farther than the resume distance from the robot.
  bool stop_at_goal = true;
  double arrive_tolerance_m = 0.05, arrive_tolerance_rad = 0.1;
  double resume_distance_m = 0.15, resume_angle_rad = 0.3;
};

struct MpcCycleRecord {
  double t_next = 0.0;
  bool accepted = false, late = false, goal_clamped = false, forced = false, cold = false;
  double solve_ms = 0.0;
  int iterations = 0;
  int foothold_keep_outs = 0;  // keep-out rows placed (PlannerParams::foothold_keep_out)
  int footholds_crossed = 0;   // steps in place moved past an edge (PlannerParams::foothold_keep_out_cross)
};

struct MpcCounters {
  int64_t cycles = 0, accepted = 0, failed = 0, late = 0, fallbacks = 0, goal_clamped = 0, forced_failures = 0;
  int64_t cold_starts = 0;      // cycles planned from rest (no plan in force)
  int64_t pending_waits = 0;    // releases skipped while a cold-start plan had not begun yet
  int64_t at_goal_cycles = 0;   // releases without replanning: standing at the goal
  int64_t arrivals = 0;         // times the robot stopped at a goal
  int64_t foothold_keep_outs = 0;             // keep-out rows placed, summed over the cycles
  int64_t cycles_with_foothold_keep_outs = 0;
  int64_t footholds_crossed = 0;              // steps in place moved past an edge, summed
  std::vector<double> solve_ms;   // per cycle, Ipopt wall time
  // The same split: refinements (a plan in force to build on, capped at N iterations) and cold
  // solves from rest (up to first_cycle_max_iterations, the robot standing meanwhile); cycles
  // without a solve (forced failures, robot down, task errors) are in neither.
  std::vector<double> refinement_solve_ms, cold_solve_ms;
  std::vector<int> iterations;    // per cycle
};

class MpcRuntime {
 public:
  using GoalFn = std::function<mpc::UserGoal(double t)>;
  using TerrainFn = std::function<terrain::TerrainPtr(double t)>;
  using CycleFn = std::function<void(const mpc::CycleReport&, const mpc::MpcPlan* plan)>;

  MpcRuntime(const MpcRuntimeConfig& config, const robot::RobotDescription& robot, mpc::MpcController* controller,
             RuntimeClock* clock, StateHistory* history, PlanBuffer<mpc::MpcPlan>* plans, GoalFn goal, TerrainFn terrain,
             CycleFn on_cycle);

  // The PeriodicTask body, released at t_k on the runtime clock.
  void release(Nanos t_k);
  // WBC thread, lockstep only: blocks until every cycle whose plan starts at or before t is done.
  void waitForPlansUpTo(double t);
  void stop();

  double period() const { return 1.0 / config_.rate_hz; }
  const MpcRuntimeConfig& config() const { return config_; }
  // Read after the threads joined: the cycles whose plans start at or before end_time (in
  // lockstep the WBC waited for each of those, so the figures depend on sim time alone).
  MpcCounters counters(double end_time) const;

 private:
  class Updates;
  void markDone(double t_next);
  MpcRuntimeConfig config_;
  const robot::RobotDescription& robot_;
  mpc::MpcController* controller_;
  RuntimeClock* clock_;
  StateHistory* history_;
  PlanBuffer<mpc::MpcPlan>* plans_;
  GoalFn goal_;
  TerrainFn terrain_;
  CycleFn on_cycle_;
  std::shared_ptr<const mpc::MpcPlan> current_;  // the newest accepted plan (MPC thread)
  std::vector<MpcCycleRecord> records_;
  int64_t pending_waits_ = 0, at_goal_cycles_ = 0, arrivals_ = 0;
  bool at_goal_ = false;
  int64_t k_ = 0;
  std::mutex done_mutex_;
  std::condition_variable done_cv_;
  double done_through_;  // t_next of the newest finished cycle
  bool stopped_ = false;
};

class PlanReferenceSource final : public ReferenceSource {
 public:
  PlanReferenceSource(const robot::RobotDescription& robot, const planner::PlannerModel& model,
                      const wbc::StandMotion& stand_up, PlanBuffer<mpc::MpcPlan>* plans, StateHistory* history,
                      MpcRuntime* lockstep_barrier);
  void sample(double t, const wbc::WbcState& state, const wbc::FootArray& feet, wbc::WbcReference* ref) override;
  void waitUntilReady(double t) override {
    if (barrier_) barrier_->waitForPlansUpTo(t);
  }
  double planAgeMs(double t) const override { return plan_in_force_ ? 1000.0 * (t - plan_t0_) : std::numeric_limits<double>::quiet_NaN(); }
  int64_t holdEvents() const { return hold_events_; }
  // Planned vs executed, recorded every few ticks (preallocated; no allocation per tick).
  void setTrackingLog(class TrackingLog* log) { tracking_ = log; }
  bool planInForce() const { return plan_in_force_; }

 private:
  void sampleReference(double t, const wbc::WbcState& state, const wbc::FootArray& feet, wbc::WbcReference* ref);
  const robot::RobotDescription& robot_;
  const planner::PlannerModel& model_;
  PlanBuffer<mpc::MpcPlan>* plans_;
  StateHistory* history_;
  MpcRuntime* barrier_;
  wbc::StandReference stand_up_;
  wbc::StandReference hold_;
  bool holding_ = false, plan_in_force_ = false, had_plan_ = false;
  double plan_t0_ = 0.0;
  int64_t hold_events_ = 0;
  class TrackingLog* tracking_ = nullptr;
};

}  // namespace stride::runtime
