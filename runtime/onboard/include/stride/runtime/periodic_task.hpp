#pragma once
// A thread released periodically on the runtime clock: in lockstep on sim time (the WBC loop
// advances the clock with each state), in real time on absolute steady-clock deadlines with
// overruns counted and skipped ahead. The MPC (rate f) and perception (6 Hz) threads are
// PeriodicTasks; so is telemetry. Per-release timing goes to a TimingRecorder without allocation.

#include <stride/runtime/clock.hpp>
#include <stride/runtime/timing_recorder.hpp>

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <functional>
#include <string>
#include <thread>
#include <vector>

namespace stride::runtime {

struct TaskOptions {
  std::string name;
  Nanos period = 0;
  Nanos first_release = 0;   // runtime time of release 0
  int rt_priority = 0;       // SCHED_FIFO priority in real time (0: leave the default policy)
  int cpu = -1;              // affinity, -1: none
};

class PeriodicTask {
 public:
  // fn(release_time) runs once per release on the task's own thread.
  PeriodicTask(const TaskOptions& options, RuntimeClock* clock, std::function<void(Nanos)> fn);
  ~PeriodicTask();
  PeriodicTask(const PeriodicTask&) = delete;
  PeriodicTask& operator=(const PeriodicTask&) = delete;

  void start();
  // Stops after the current release (the clock must be stopped too, or advance, to wake it).
  void stopAndJoin();

  // Lockstep joins: blocks until every release at a runtime time <= t has finished (true), or
  // the task stopped (false). The WBC loop calls it so that a plan started at tick k is used
  // from tick k + 1 whatever the machine's speed (determinism). Never used in real time.
  bool waitForReleasesUpTo(Nanos t);

  TimingRecorder& timing() { return timing_; }
  std::int64_t releases() const { return releases_.load(); }
  std::int64_t overrunsSkipped() const { return skipped_.load(); }
  bool rtPriorityApplied() const { return rt_applied_.load(); }
  // The flag itself, for telemetry that reads it while the task runs (ThreadTimingInfo).
  const std::atomic<bool>* rtPriorityFlag() const { return &rt_applied_; }

 private:
  void run();
  TaskOptions options_;
  RuntimeClock* clock_;
  std::function<void(Nanos)> fn_;
  TimingRecorder timing_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<std::int64_t> releases_{0}, skipped_{0};
  std::atomic<bool> rt_applied_{false};
  std::mutex done_mutex_;
  std::condition_variable done_cv_;
  Nanos next_release_ = 0;  // the release not yet finished (guarded by done_mutex_)
  bool finished_ = false;
};

// What asking for real-time scheduling gave (errno 0: applied or not asked).
struct RealtimeResult {
  bool priority = false;   // SCHED_FIFO at the priority
  int priority_error = 0;  // errno of pthread_setschedparam (EPERM without the permission)
  bool affinity = false;   // pinned to the cpu
  int affinity_error = 0;
};

// Best effort: SCHED_FIFO at `priority` (0: leave the policy) and CPU affinity (-1: none) for
// the calling thread. Where not permitted it prints one clear line on stderr naming the thread
// (before its loop starts, never inside it) and the caller goes on with the default policy;
// the timing telemetry carries the flags (timing_stats_t rt_priority, cpu).
RealtimeResult applyRealtimeScheduling(const char* thread_name, int priority, int cpu);
// Same, silent; returns whether the priority was applied.
bool applyRealtimeScheduling(int priority, int cpu);

// Names (comm) of this process's threads whose affinity allows `cpu`, from /proc/self/task
// (Linux); threads that end while it reads are skipped.
std::vector<std::string> threadsAllowedOnCpu(int cpu);

// The calling thread runs at SCHED_FIFO `priority` for this object's life (0, or not permitted:
// nothing changes), then gets its policy back. Threads created meanwhile inherit it (glibc's
// default PTHREAD_INHERIT_SCHED): that is how LCM's internal receive thread, started by the first
// subscribe, gets a real-time priority. Without one it waited behind everything else, states
// reached the WBC late and commands the simulator late (stale ticks, watchdog damping).
class ScopedRealtimePriority {
 public:
  explicit ScopedRealtimePriority(int priority);
  ~ScopedRealtimePriority();
  ScopedRealtimePriority(const ScopedRealtimePriority&) = delete;
  ScopedRealtimePriority& operator=(const ScopedRealtimePriority&) = delete;
  bool applied() const { return applied_; }

 private:
  bool applied_ = false;
  int old_policy_ = 0;
  int old_priority_ = 0;
};

}  // namespace stride::runtime
