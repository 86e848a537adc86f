// The real-time WBC tick path allocates nothing on the C++ heap: WbcLoop on the steady clock with
// absolute deadlines, the LCM HAL (udpm on loopback) and the whole-body controller, fed standing
// states at 400 Hz by a peer thread that also stalls once (watchdog: damping commands). The
// global operator new counts on the WBC thread only, from its 20th tick (set-up done) to its
// 400th: wake-ups, HAL reads and writes, the QP, the damping path and the timing recorder.
#include <stride/runtime/lcm_hal.hpp>
#include <stride/runtime/wbc_loop.hpp>
#include <stride/wbc/controller_model.hpp>

#include <lcm/lcm-cpp.hpp>
#include <stride_lcm/channels.hpp>
#include <stride_lcm/robot_state_t.hpp>

#include <gtest/gtest.h>

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <new>
#include <thread>

namespace {
thread_local bool t_counting = false;
std::atomic<long> g_allocations{0};
void count() {
  if (t_counting) g_allocations.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace

void* operator new(std::size_t n) {
  count();
  void* p = std::malloc(n == 0 ? 1 : n);
  if (!p) throw std::bad_alloc();
  return p;
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, std::align_val_t al) {
  count();
  const auto a = static_cast<std::size_t>(al);
  void* p = std::aligned_alloc(a, (n + a - 1) & ~(a - 1));
  if (!p) throw std::bad_alloc();
  return p;
}
void* operator new[](std::size_t n, std::align_val_t al) { return operator new(n, al); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

using namespace stride;
using namespace stride::runtime;

TEST(WbcLoopNoAllocation, CounterSeesThisThreadsAllocations) {
  g_allocations = 0;
  t_counting = true;
  auto* v = new std::vector<double>(10);
  t_counting = false;
  delete v;
  EXPECT_GE(g_allocations.load(), 2);
}

TEST(WbcLoopNoAllocation, RealTimeTicksAllocateNothing) {
  const auto desc = robot::RobotDescription::fromUrdfFile(robot::RobotDescription::defaultUrdfPath());
  const std::string url = "udpm://239.255.76.67:" + std::to_string(30000 + getpid() % 20000) + "?ttl=0";
  SteadyClock clock;
  LcmHal hal(url, FrameCheckOptions{}, &clock);
  wbc::WholeBodyController controller(desc, wbc::ControllerModel::build(desc), wbc::WbcGains{}, 0.0025);
  StandReferenceSource reference(desc, wbc::StandMotion{});
  WbcLoopOptions o;
  o.duration_s = 2.5;  // runtime time, counted from the clock's construction (set-up included)
  o.stream_end_timeout = 500000000;
  o.rt_priority = 0;  // SCHED_FIFO changes nothing about allocation; stay polite on a shared machine
  WbcLoop loop(o, &hal, &clock, &controller, &reference);
  std::atomic<int> ticks{0};
  g_allocations = 0;
  loop.on_tick = [&](Nanos) {
    const int k = ++ticks;
    if (k == 20) t_counting = true;
    if (k == 400) t_counting = false;
  };

  // The robot side: standing states at 400 Hz on an absolute grid, silent for 50 ms at 0.6 s.
  std::atomic<bool> stop{false};
  std::thread peer([&] {
    lcm::LCM lcm(url);
    stride_lcm::robot_state_t s{};
    for (int j = 0; j < 12; ++j) s.joint_pos[j] = desc.nominalJoints()[j];
    s.base_pos[2] = desc.srbd().nominal_base_height;
    s.base_quat[0] = s.imu_quat[0] = 1;
    s.imu_acc[2] = 9.81;
    for (int leg = 0; leg < 4; ++leg) {
      s.foot_contact[leg] = true;
      s.foot_contact_force[leg] = 128;
    }
    auto next = std::chrono::steady_clock::now();
    for (std::int64_t n = 0; !stop.load(); ++n) {
      s.seq = n;
      s.utime = n * 2500;
      if (n < 300 || n >= 320) lcm.publish(stride_lcm::channels::kState, &s);
      next += std::chrono::microseconds(2500);
      std::this_thread::sleep_until(next);
    }
  });
  std::thread wbc([&] { loop.run(); });
  wbc.join();
  stop.store(true);
  peer.join();

  const WbcLoopStats& st = loop.stats();
  EXPECT_GE(ticks.load(), 400);
  EXPECT_GT(st.commands, 380);
  EXPECT_GE(st.watchdog_trips, 1) << "the stall took the damping path";
  EXPECT_GT(st.damping_commands, 0);
  EXPECT_EQ(g_allocations.load(), 0) << "heap allocations on the WBC thread during ticks 20..400";
}
