#pragma once
// The runtime clock every thread of the onboard runtime is released on.
//   LockstepClock  sim time: advanced by the WBC loop to each accepted state's utime, so what a
//                  thread does depends on sim time alone, never on how fast this machine is.
//   SteadyClock    CLOCK_MONOTONIC since construction; sleeps to absolute deadlines
//                  (clock_nanosleep TIMER_ABSTIME), so lateness does not accumulate.
// Times are nanoseconds since the run started (runtime time).

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>

namespace stride::runtime {

using Nanos = std::int64_t;
inline constexpr Nanos kNanosPerSecond = 1000000000;
inline double toSeconds(Nanos t) { return static_cast<double>(t) * 1e-9; }
inline Nanos fromSeconds(double s) { return static_cast<Nanos>(s * 1e9 + (s >= 0 ? 0.5 : -0.5)); }

// CLOCK_MONOTONIC in nanoseconds: for measuring execution times in either mode.
Nanos monotonicNow();

class RuntimeClock {
 public:
  virtual ~RuntimeClock() = default;
  virtual Nanos now() const = 0;
  // Blocks until now() >= t; false if the clock was stopped (shutdown) before that.
  virtual bool sleepUntil(Nanos t) = 0;
  virtual void stop() = 0;
  virtual bool stopped() const = 0;
  virtual bool lockstep() const = 0;
};

class SteadyClock final : public RuntimeClock {
 public:
  SteadyClock();
  Nanos now() const override;
  bool sleepUntil(Nanos t) override;
  void stop() override { stopped_.store(true); }
  bool stopped() const override { return stopped_.load(); }
  bool lockstep() const override { return false; }

 private:
  Nanos epoch_;  // monotonicNow() at construction
  std::atomic<bool> stopped_{false};
};

class LockstepClock final : public RuntimeClock {
 public:
  Nanos now() const override { return now_.load(std::memory_order_acquire); }
  bool sleepUntil(Nanos t) override;
  void stop() override;
  bool stopped() const override { return stopped_.load(); }
  bool lockstep() const override { return true; }
  // Sets the time (monotonic: an earlier time is ignored) and releases sleepers that are due.
  void advanceTo(Nanos t);

 private:
  std::atomic<Nanos> now_{0};
  std::atomic<bool> stopped_{false};
  mutable std::mutex mutex_;
  std::condition_variable cv_;
};

}  // namespace stride::runtime
