#include "stride/runtime/timing_recorder.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace stride::runtime {

TimingRecorder::TimingRecorder(std::string thread_name, double period_ms, size_t capacity)
    : name_(std::move(thread_name)), period_ms_(period_ms), ring_(std::max<size_t>(capacity, 2)) {}

void TimingRecorder::record(const TickSample& s) noexcept {
  const size_t head = head_.load(std::memory_order_relaxed);
  const size_t next = (head + 1) % ring_.size();
  if (next == tail_.load(std::memory_order_acquire)) {
    dropped_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  ring_[head] = s;
  head_.store(next, std::memory_order_release);
  recorded_.fetch_add(1, std::memory_order_relaxed);
}

size_t TimingRecorder::drain(std::vector<TickSample>* out, size_t max) {
  size_t n = 0;
  size_t tail = tail_.load(std::memory_order_relaxed);
  const size_t head = head_.load(std::memory_order_acquire);
  while (tail != head && n < max) {
    out->push_back(ring_[tail]);
    tail = (tail + 1) % ring_.size();
    ++n;
  }
  tail_.store(tail, std::memory_order_release);
  return n;
}

Distribution Distribution::of(std::vector<double> v) {
  Distribution d;
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  d.count = v.size();
  if (v.empty()) return d;
  std::sort(v.begin(), v.end());
  auto rank = [&](double q) {
    const size_t k = static_cast<size_t>(std::ceil(q * static_cast<double>(v.size())));
    return v[std::min(v.size() - 1, k == 0 ? 0 : k - 1)];
  };
  d.p50 = rank(0.5);
  d.p90 = rank(0.9);
  d.p99 = rank(0.99);
  d.p999 = rank(0.999);
  d.max = v.back();
  d.min = v.front();
  d.mean = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
  return d;
}

void Log2Histogram::add(double value_ms) {
  if (!std::isfinite(value_ms)) return;
  const double us = std::max(0.0, value_ms * 1000.0);
  size_t k = us < 1.0 ? 0 : static_cast<size_t>(std::floor(std::log2(us))) + 1;
  if (counts.size() <= k) counts.resize(k + 1, 0);
  ++counts[k];
}

double Log2Histogram::binUpperMs(size_t k) const { return std::ldexp(1.0, static_cast<int>(k)) / 1000.0; }

}  // namespace stride::runtime
