#pragma once
// Plans crossing from the MPC thread to the 400 Hz WBC thread. The reader never blocks, never
// allocates and never frees: new plans arrive through a lock-free single-producer queue, wait as
// "pending" until their start time, and plans the reader is done with go back through a second
// queue so their memory is released on the producer's thread. Type T needs `double startTime() const`.

#include <array>
#include <atomic>
#include <cstddef>
#include <memory>
#include <utility>

namespace stride::runtime {

// Fixed-capacity single-producer single-consumer queue of move-only values (no allocation).
template <typename V, size_t N>
class SpscQueue {
 public:
  bool push(V&& v) noexcept {
    const size_t h = head_.load(std::memory_order_relaxed), n = (h + 1) % N;
    if (n == tail_.load(std::memory_order_acquire)) return false;
    slots_[h] = std::move(v);
    head_.store(n, std::memory_order_release);
    return true;
  }
  bool pop(V* out) noexcept {
    const size_t t = tail_.load(std::memory_order_relaxed);
    if (t == head_.load(std::memory_order_acquire)) return false;
    *out = std::move(slots_[t]);
    tail_.store((t + 1) % N, std::memory_order_release);
    return true;
  }

 private:
  std::array<V, N> slots_{};
  std::atomic<size_t> head_{0}, tail_{0};
};

template <typename T>
class PlanBuffer {
 public:
  using Ptr = std::shared_ptr<const T>;

  // Producer (MPC thread). Returns false if the reader has not taken the previous plans yet
  // (the queue holds 4); the plan is then dropped here, on the producer's side.
  bool publish(Ptr plan) {
    collectGarbage();
    return incoming_.push(std::move(plan));
  }
  // Producer: releases plans the reader has retired (their destructors run here).
  void collectGarbage() {
    Ptr p;
    while (retired_.pop(&p)) p.reset();
  }

  // Reader (WBC thread), once per tick: takes new plans and switches to the newest one whose
  // start time has come. Returns the active plan, or nullptr if none has started yet. O(1), no
  // allocation, no locks, no frees.
  const T* active(double now) noexcept {
    Ptr p;
    while (incoming_.pop(&p)) {
      if (pending_) retire(std::move(pending_));  // superseded before it started
      pending_ = std::move(p);
    }
    if (pending_ && now >= pending_->startTime()) {
      if (active_) retire(std::move(active_));
      active_ = std::move(pending_);
      ++switches_;
    }
    return active_.get();
  }
  // Reader: drop the active plan (e.g. the safe-stand fallback), handing it back for release.
  void clearActive() noexcept {
    if (active_) retire(std::move(active_));
  }
  long switches() const noexcept { return switches_; }
  long retireOverflows() const noexcept { return retire_overflows_; }

 private:
  // Every retired plan was published, and publish() collects first, so at most a few are ever
  // outstanding: the queue cannot fill in use. Were it full, the plan is freed here and counted.
  void retire(Ptr&& p) noexcept {
    if (!retired_.push(std::move(p))) {
      ++retire_overflows_;
      p.reset();
    }
  }
  SpscQueue<Ptr, 5> incoming_;
  SpscQueue<Ptr, 9> retired_;
  Ptr active_, pending_;
  long switches_ = 0, retire_overflows_ = 0;
};

}  // namespace stride::runtime
