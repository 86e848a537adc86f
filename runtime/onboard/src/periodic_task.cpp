#include "stride/runtime/periodic_task.hpp"

#include <pthread.h>
#include <sched.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <cstring>
#include <limits>

namespace stride::runtime {
namespace {

RealtimeResult applyQuietly(int priority, int cpu) {
  RealtimeResult r;
  if (cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    r.affinity_error = pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
    r.affinity = r.affinity_error == 0;
  }
  if (priority > 0) {
    sched_param sp{};
    sp.sched_priority = priority;
    r.priority_error = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    r.priority = r.priority_error == 0;
  }
  return r;
}

}  // namespace

ScopedRealtimePriority::ScopedRealtimePriority(int priority) {
  if (priority <= 0) return;
  sched_param old{};
  if (pthread_getschedparam(pthread_self(), &old_policy_, &old) != 0) return;
  old_priority_ = old.sched_priority;
  sched_param sp{};
  sp.sched_priority = priority;
  applied_ = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;
}

ScopedRealtimePriority::~ScopedRealtimePriority() {
  if (!applied_) return;
  sched_param sp{};
  sp.sched_priority = old_priority_;
  pthread_setschedparam(pthread_self(), old_policy_, &sp);
}

RealtimeResult applyRealtimeScheduling(const char* thread_name, int priority, int cpu) {
  // Named threads ("stride-wbc", ...) for top -H, perf and ftrace; Linux allows 15 characters.
  char name[16];
  std::snprintf(name, sizeof name, "stride-%s", thread_name);
  pthread_setname_np(pthread_self(), name);
  const RealtimeResult r = applyQuietly(priority, cpu);
  if (priority > 0 && !r.priority)
    std::fprintf(stderr,
                 "stride_onboard: %s thread: SCHED_FIFO priority %d not permitted (%s); running with the default "
                 "policy, timing telemetry rt_priority=false (needs CAP_SYS_NICE or an rtprio limit)\n",
                 thread_name, priority, std::strerror(r.priority_error));
  if (cpu >= 0 && !r.affinity)
    std::fprintf(stderr, "stride_onboard: %s thread: CPU affinity to cpu %d refused (%s); not pinned\n", thread_name,
                 cpu, std::strerror(r.affinity_error));
  return r;
}

bool applyRealtimeScheduling(int priority, int cpu) { return applyQuietly(priority, cpu).priority; }

std::vector<std::string> threadsAllowedOnCpu(int cpu) {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator("/proc/self/task", ec)) {
    const std::string tid_text = entry.path().filename().string();
    char* end = nullptr;
    const long tid = std::strtol(tid_text.c_str(), &end, 10);
    if (end == tid_text.c_str() || *end != '\0') continue;
    cpu_set_t set;
    CPU_ZERO(&set);
    if (sched_getaffinity(static_cast<pid_t>(tid), sizeof set, &set) != 0 || !CPU_ISSET(cpu, &set)) continue;
    std::ifstream comm(entry.path() / "comm");
    std::string name;
    if (std::getline(comm, name)) names.push_back(name);
  }
  return names;
}

PeriodicTask::PeriodicTask(const TaskOptions& options, RuntimeClock* clock, std::function<void(Nanos)> fn)
    : options_(options), clock_(clock), fn_(std::move(fn)),
      timing_(options.name, static_cast<double>(options.period) * 1e-6, 4096) {}

PeriodicTask::~PeriodicTask() { stopAndJoin(); }

void PeriodicTask::start() {
  {
    std::lock_guard<std::mutex> lock(done_mutex_);
    next_release_ = options_.first_release;
    finished_ = false;
  }
  thread_ = std::thread(&PeriodicTask::run, this);
}

bool PeriodicTask::waitForReleasesUpTo(Nanos t) {
  std::unique_lock<std::mutex> lock(done_mutex_);
  done_cv_.wait(lock, [&] { return finished_ || next_release_ > t; });
  return next_release_ > t;
}

void PeriodicTask::stopAndJoin() {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
  {
    std::lock_guard<std::mutex> lock(done_mutex_);
    finished_ = true;
  }
  done_cv_.notify_all();
}

void PeriodicTask::run() {
  if (!clock_->lockstep())
    rt_applied_.store(applyRealtimeScheduling(options_.name.c_str(), options_.rt_priority, options_.cpu).priority);
  Nanos release = options_.first_release;
  const Nanos start_mono = monotonicNow();
  std::int64_t tick = 0;
  while (!stop_.load()) {
    if (!clock_->sleepUntil(release) || stop_.load()) break;
    const Nanos begin = monotonicNow();
    const Nanos late = clock_->lockstep() ? 0 : clock_->now() - release;
    fn_(release);
    const Nanos end = monotonicNow();
    TickSample s;
    s.tick = tick++;
    s.release_ms = static_cast<double>(begin - start_mono) * 1e-6;
    s.lateness_ms = static_cast<double>(late) * 1e-6;
    s.exec_ms = static_cast<double>(end - begin) * 1e-6;
    s.missed = !clock_->lockstep() && clock_->now() > release + options_.period;
    s.plan_age_ms = std::numeric_limits<double>::quiet_NaN();
    release += options_.period;
    if (!clock_->lockstep()) {
      // Skip releases that already passed instead of bursting to catch up.
      const Nanos now = clock_->now();
      while (release <= now) {
        release += options_.period;
        ++s.skipped;
      }
      skipped_.fetch_add(s.skipped);
    }
    timing_.record(s);
    releases_.fetch_add(1);
    {
      std::lock_guard<std::mutex> lock(done_mutex_);
      next_release_ = release;
    }
    done_cv_.notify_all();
  }
  {
    std::lock_guard<std::mutex> lock(done_mutex_);
    finished_ = true;
  }
  done_cv_.notify_all();
}

}  // namespace stride::runtime
