#include "stride/runtime/telemetry.hpp"

#include <lcm/lcm-cpp.hpp>
#include <stride_lcm/channels.hpp>
#include <stride_lcm/timing_samples_t.hpp>
#include <stride_lcm/timing_stats_t.hpp>

#include <stdexcept>

namespace stride::runtime {

TimingPublisher::TimingPublisher(const std::string& url, const RuntimeClock* clock)
    : lcm_(std::make_unique<lcm::LCM>(url)), clock_(clock) {
  if (!lcm_->good()) throw std::runtime_error("telemetry: LCM could not start on '" + url + "'");
}

TimingPublisher::~TimingPublisher() = default;

void TimingPublisher::add(const ThreadTimingInfo& info) { entries_.push_back(Entry{info}); }

void TimingPublisher::publishWindow() {
  for (Entry& e : entries_) {
    scratch_.clear();
    e.info.recorder->drain(&scratch_);
    std::vector<double> late, exec;
    std::int64_t misses = 0;
    late.reserve(scratch_.size());
    exec.reserve(scratch_.size());
    for (const TickSample& s : scratch_) {
      late.push_back(s.lateness_ms);
      exec.push_back(s.exec_ms);
      misses += s.missed ? 1 : 0;
    }
    e.ticks_total += static_cast<std::int64_t>(scratch_.size());
    e.misses_total += misses;
    const Distribution dl = Distribution::of(late), de = Distribution::of(exec);
    stride_lcm::timing_stats_t m;
    m.utime = clock_->now() / 1000;
    m.seq = ++seq_;
    m.thread_name = e.info.recorder->threadName();
    m.period_ms = e.info.recorder->periodMs();
    m.ticks = static_cast<std::int64_t>(scratch_.size());
    m.ticks_total = e.ticks_total;
    m.deadline_misses = misses;
    m.deadline_misses_total = e.misses_total;
    m.overruns_skipped = e.info.overruns_skipped ? *e.info.overruns_skipped : 0;
    m.jitter_p50_ms = dl.p50;
    m.jitter_p99_ms = dl.p99;
    m.jitter_max_ms = dl.max;
    m.exec_p50_ms = de.p50;
    m.exec_p99_ms = de.p99;
    m.exec_max_ms = de.max;
    m.rt_priority = e.info.rt_priority_live ? e.info.rt_priority_live->load() : e.info.rt_priority;
    m.memory_locked = memory_locked_ ? memory_locked_->load() : e.info.memory_locked;
    m.cpu = e.info.cpu;
    lcm_->publish(stride_lcm::channels::kTiming, &m);
    ++published_;
    if (scratch_.empty()) continue;
    stride_lcm::timing_samples_t raw;
    raw.utime = m.utime;
    raw.seq = ++e.samples_seq;
    raw.thread_name = m.thread_name;
    raw.period_ms = m.period_ms;
    raw.first_tick = scratch_.front().tick;
    raw.dropped_total = e.info.recorder->dropped();
    raw.n = static_cast<std::int32_t>(scratch_.size());
    for (const TickSample& s : scratch_) {
      raw.release_ms.push_back(s.release_ms);
      raw.lateness_ms.push_back(s.lateness_ms);
      raw.exec_ms.push_back(s.exec_ms);
      raw.missed.push_back(s.missed);
      raw.skipped.push_back(s.skipped);
      raw.plan_age_ms.push_back(s.plan_age_ms);
    }
    lcm_->publish(stride_lcm::channels::kTimingSamples, &raw);
    ++published_;
  }
}

}  // namespace stride::runtime
