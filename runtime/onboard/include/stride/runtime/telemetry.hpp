#pragma once
// Timing telemetry from a low-priority thread: drains the per-tick recorders of the runtime's
// threads and publishes, per thread, a timing_stats_t window summary on STRIDE_TIMING and the raw
// samples (timing_samples_t) on STRIDE_TIMING_SAMPLES, for lcm-spy, lcm-logger and stride_audit.

#include <stride/runtime/clock.hpp>
#include <stride/runtime/timing_recorder.hpp>

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace lcm {
class LCM;
}

namespace stride::runtime {

struct ThreadTimingInfo {
  TimingRecorder* recorder = nullptr;
  bool rt_priority = false;  // used when rt_priority_live is null
  bool memory_locked = false;
  int cpu = -1;
  const std::int64_t* overruns_skipped = nullptr;  // optional running total
  // Read at every window: a thread sets its flag only once it runs (PeriodicTask::rtPriorityFlag,
  // WbcLoop::rtPriorityFlag).
  const std::atomic<bool>* rt_priority_live = nullptr;
};

class TimingPublisher {
 public:
  TimingPublisher(const std::string& lcm_url, const RuntimeClock* clock);
  ~TimingPublisher();
  void add(const ThreadTimingInfo& info);
  // The process's mlockall result, reported for every thread (memory locking is process-wide).
  void setMemoryLocked(const std::atomic<bool>* flag) { memory_locked_ = flag; }
  // Drains every recorder and publishes one window per thread (called from the telemetry task).
  void publishWindow();
  std::int64_t messagesPublished() const { return published_; }

 private:
  struct Entry {
    ThreadTimingInfo info;
    std::int64_t ticks_total = 0, misses_total = 0, samples_seq = 0;
  };
  std::unique_ptr<lcm::LCM> lcm_;
  const RuntimeClock* clock_;
  std::vector<Entry> entries_;
  std::vector<TickSample> scratch_;
  std::int64_t seq_ = 0, published_ = 0;
  const std::atomic<bool>* memory_locked_ = nullptr;
};

}  // namespace stride::runtime
