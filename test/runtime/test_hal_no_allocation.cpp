// The HAL's per-frame path allocates nothing on the C++ heap: this binary replaces the global
// operator new and counts while states are read and commands written over LCM.
#include <stride/runtime/lcm_hal.hpp>

#include <lcm/lcm-cpp.hpp>
#include <stride_lcm/channels.hpp>
#include <stride_lcm/robot_state_t.hpp>

#include <gtest/gtest.h>

#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <new>

namespace {
std::atomic<long> g_allocations{0};
std::atomic<bool> g_counting{false};
}  // namespace

void* operator new(std::size_t n) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  void* p = std::malloc(n == 0 ? 1 : n);
  if (!p) throw std::bad_alloc();
  return p;
}
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

using namespace stride::runtime;

TEST(LcmHalNoAllocation, ReadAndWriteAllocateNothing) {
  const std::string url = "udpm://239.255.76.67:" + std::to_string(40000 + getpid() % 10000) + "?ttl=0";
  LockstepClock clock;
  LcmHal hal(url, FrameCheckOptions{}, &clock);
  lcm::LCM peer(url);
  ASSERT_TRUE(peer.good());
  stride_lcm::robot_state_t s{};
  s.base_quat[0] = 1;
  s.imu_quat[0] = 1;  // a zero quaternion is out of range
  SensorFrame f;
  CommandFrame c;
  c.mode = CommandFrame::Mode::TorquePd;
  int fresh = 0;
  // Warm-up frame, then count.
  s.seq = 0;
  peer.publish(stride_lcm::channels::kState, &s);
  ASSERT_EQ(hal.read(&f, 1000000000), ReadStatus::Fresh);
  ASSERT_TRUE(hal.write(c));
  for (int k = 1; k <= 50; ++k) {
    s.seq = k;
    s.utime = k * 2500;
    peer.publish(stride_lcm::channels::kState, &s);  // the peer's allocation is not counted
    g_allocations = 0;
    g_counting = true;
    const bool ok = hal.read(&f, 1000000000) == ReadStatus::Fresh;
    c.state_seq = f.seq;
    hal.write(c);
    g_counting = false;
    fresh += ok ? 1 : 0;
    EXPECT_EQ(g_allocations.load(), 0) << "tick " << k;
  }
  EXPECT_EQ(fresh, 50);
  // The counter sees lcm-cpp's own allocations: its typed publish allocates the encode buffer.
  g_allocations = 0;
  g_counting = true;
  peer.publish(stride_lcm::channels::kState, &s);
  g_counting = false;
  EXPECT_GE(g_allocations.load(), 1);
  EXPECT_EQ(hal.counters().commands_sent, 51);
}
