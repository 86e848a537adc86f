#include "stride/runtime/clock.hpp"

#include <cerrno>
#include <ctime>

namespace stride::runtime {

Nanos monotonicNow() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<Nanos>(ts.tv_sec) * kNanosPerSecond + ts.tv_nsec;
}

SteadyClock::SteadyClock() : epoch_(monotonicNow()) {}

Nanos SteadyClock::now() const { return monotonicNow() - epoch_; }

bool SteadyClock::sleepUntil(Nanos t) {
  // Sleep in slices of at most 50 ms so stop() is seen promptly; each slice is an absolute
  // deadline on CLOCK_MONOTONIC.
  constexpr Nanos kSlice = 50000000;
  for (;;) {
    if (stopped_.load()) return false;
    const Nanos now_abs = monotonicNow();
    const Nanos target_abs = epoch_ + t;
    if (now_abs >= target_abs) return true;
    const Nanos wake = target_abs - now_abs > kSlice ? now_abs + kSlice : target_abs;
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(wake / kNanosPerSecond);
    ts.tv_nsec = static_cast<long>(wake % kNanosPerSecond);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
  }
}

bool LockstepClock::sleepUntil(Nanos t) {
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait(lock, [&] { return stopped_.load() || now_.load() >= t; });
  return !stopped_.load() || now_.load() >= t;
}

void LockstepClock::stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopped_.store(true);
  }
  cv_.notify_all();
}

void LockstepClock::advanceTo(Nanos t) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (t <= now_.load()) return;
    now_.store(t, std::memory_order_release);
  }
  cv_.notify_all();
}

}  // namespace stride::runtime
