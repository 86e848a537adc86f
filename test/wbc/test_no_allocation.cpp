// Proof that a WBC tick does not allocate: this binary replaces the global operator new and
// counts every heap allocation made while ticking (after the first, set-up tick).
#include "wbc_test_util.hpp"

#include <stride/wbc/stand_reference.hpp>
#include <stride/wbc/whole_body_controller.hpp>

#include <gtest/gtest.h>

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
void* operator new(std::size_t n, std::align_val_t al) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  void* p = std::aligned_alloc(static_cast<std::size_t>(al), (n + static_cast<std::size_t>(al) - 1) & ~(static_cast<std::size_t>(al) - 1));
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

using namespace stride::wbc;
using namespace stride::wbc::test;

TEST(WbcNoAllocation, CounterSeesAllocations) {
  // The counter works: a vector allocation during counting is seen.
  g_allocations = 0;
  g_counting = true;
  auto* v = new std::vector<double>(100);
  g_counting = false;
  delete v;
  EXPECT_GE(g_allocations.load(), 2);
}

TEST(WbcNoAllocation, TicksAllocateNothing) {
  for (bool reinit : {false, true}) {
    WbcGains g;
    g.reinit_on_contact_change = reinit;
    WholeBodyController wbc(description(), ControllerModel::fromUrdfFile(stride::robot::RobotDescription::defaultUrdfPath()), g,
                            0.0025);
    StandMotion mo;
    mo.sway = BaseSway{0.05, 0.17, 0.5, 0.0, 0.05, 0.01, 0.0};
    StandReference sr(description(), mo);
    WbcState s = nominalState();
    const_cast<ControllerModel&>(wbc.model()).update(s);
    FootArray feet;
    for (int leg = 0; leg < kNumLegs; ++leg) feet[leg] = wbc.model().footPosition(leg);
    sr.start(0.0, s, feet);
    WbcReference ref;
    sr.sample(0.0, &ref);
    wbc.tick(s, ref);  // set-up tick
    long solved = 0;
    g_allocations = 0;
    g_counting = true;
    for (int k = 1; k <= 400; ++k) {
      s.time = 0.0025 * k;
      s.qd.setConstant(0.01 * std::sin(0.1 * k));
      sr.sample(s.time, &ref);
      if ((k / 50) % 2 == 1) {  // a swing foot now and then: the stance set changes
        ref.contact[k % 4] = false;
        s.foot_contact[k % 4] = false;
      } else {
        s.foot_contact = {true, true, true, true};
      }
      if (wbc.tick(s, ref).solved) ++solved;
    }
    g_counting = false;
    EXPECT_EQ(g_allocations.load(), 0) << "reinit_on_contact_change " << reinit;
    EXPECT_GT(solved, 390);
  }
}
