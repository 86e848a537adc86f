#pragma once
// Per-tick timing of a periodic thread, recorded from the real-time side without allocation,
// locks or logging, and drained by a low-priority telemetry thread (single producer, single
// consumer ring). When the ring is full a sample is dropped and counted, never blocked on.

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace stride::runtime {

struct TickSample {
  int64_t tick = 0;            // release index since the thread started
  double release_ms = 0.0;     // actual release time, ms since the thread started
  double lateness_ms = 0.0;    // actual - scheduled release
  double exec_ms = 0.0;        // execution time
  bool missed = false;         // not finished before the next release
  int32_t skipped = 0;         // releases skipped before this one (overrun catch-up)
  double plan_age_ms = 0.0;    // NaN where not applicable
};

class TimingRecorder {
 public:
  TimingRecorder(std::string thread_name, double period_ms, size_t capacity = 16384);
  TimingRecorder(const TimingRecorder&) = delete;
  TimingRecorder& operator=(const TimingRecorder&) = delete;

  // Producer (the timed thread): O(1), no allocation.
  void record(const TickSample& s) noexcept;
  // Consumer (telemetry thread): appends up to max samples to out, oldest first.
  size_t drain(std::vector<TickSample>* out, size_t max = SIZE_MAX);

  const std::string& threadName() const { return name_; }
  double periodMs() const { return period_ms_; }
  int64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }
  int64_t recorded() const { return recorded_.load(std::memory_order_relaxed); }

 private:
  std::string name_;
  double period_ms_;
  std::vector<TickSample> ring_;
  std::atomic<size_t> head_{0};  // next write (producer)
  std::atomic<size_t> tail_{0};  // next read (consumer)
  std::atomic<int64_t> dropped_{0};
  std::atomic<int64_t> recorded_{0};
};

// Order statistics over a set of values (sorted copy, nearest-rank percentiles).
struct Distribution {
  size_t count = 0;
  double p50 = 0, p90 = 0, p99 = 0, p999 = 0, max = 0, mean = 0, min = 0;
  static Distribution of(std::vector<double> values);
};

// Nearest-rank p50 / p99 / max of a set of values (0 for an empty set), for run summaries.
struct Summary3 {
  double p50 = 0.0, p99 = 0.0, max = 0.0;
};
template <typename T>
Summary3 summarize(const std::vector<T>& values) {
  std::vector<double> v(values.begin(), values.end());
  const Distribution d = Distribution::of(std::move(v));
  return Summary3{d.p50, d.p99, d.max};
}

// Histogram with log2 bins in microseconds: bin 0 holds [0, 1) us, bin k holds [2^(k-1), 2^k) us.
struct Log2Histogram {
  std::vector<int64_t> counts;
  void add(double value_ms);
  double binUpperMs(size_t k) const;
};

}  // namespace stride::runtime
