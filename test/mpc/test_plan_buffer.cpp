// PlanBuffer: plans switch exactly at their start time, superseded plans are skipped, and every
// plan is destroyed on the producer's thread, never on the reader's.
#include <stride/runtime/plan_buffer.hpp>

#include <gtest/gtest.h>

#include <atomic>
#include <thread>
#include <vector>

using stride::runtime::PlanBuffer;

namespace {
std::atomic<int> destroyed_on_reader{0}, destroyed_total{0};
thread_local bool is_reader = false;

struct Plan {
  Plan(double s, int i) : start(s), id(i) {}
  double start = 0.0;
  int id = 0;
  double startTime() const { return start; }
  ~Plan() {
    destroyed_total.fetch_add(1);
    if (is_reader) destroyed_on_reader.fetch_add(1);
  }
};
}  // namespace

TEST(PlanBuffer, SwitchesAtStartTimeAndSkipsSupersededPlans) {
  PlanBuffer<Plan> buf;
  EXPECT_EQ(buf.active(0.0), nullptr);
  buf.publish(std::make_shared<Plan>(1.0, 1));
  EXPECT_EQ(buf.active(0.5), nullptr) << "not started yet";
  ASSERT_NE(buf.active(1.0), nullptr);
  EXPECT_EQ(buf.active(1.0)->id, 1);
  buf.publish(std::make_shared<Plan>(2.0, 2));
  buf.publish(std::make_shared<Plan>(2.1, 3));  // supersedes 2 before it starts
  EXPECT_EQ(buf.active(2.05)->id, 1) << "plan 3 starts at 2.1; 2 was superseded";
  EXPECT_EQ(buf.active(2.1)->id, 3);
  EXPECT_EQ(buf.switches(), 2);
}

TEST(PlanBuffer, ReaderNeverFreesUnderConcurrency) {
  destroyed_on_reader = 0;
  destroyed_total = 0;
  const int kPlans = 3000;
  {
    PlanBuffer<Plan> buf;
    std::atomic<double> now{0.0};
    std::atomic<bool> done{false};
    std::thread reader([&] {
      is_reader = true;
      int last_id = 0;
      for (int tick = 0; !done.load(); ++tick) {
        const double t = tick * 0.0025;
        now.store(t);
        const Plan* p = buf.active(t);
        if (p) {
          ASSERT_GE(p->id, last_id) << "plans go forward";
          ASSERT_LE(p->startTime(), t);
          last_id = p->id;
        }
        std::this_thread::yield();
      }
    });
    for (int k = 1; k <= kPlans; ++k) {
      while (now.load() < (k - 1) * 0.01) std::this_thread::yield();
      buf.publish(std::make_shared<Plan>(k * 0.01, k));
    }
    done = true;
    reader.join();
    buf.collectGarbage();
    EXPECT_EQ(buf.retireOverflows(), 0);
  }
  EXPECT_EQ(destroyed_total.load(), kPlans);
  EXPECT_EQ(destroyed_on_reader.load(), 0) << "a plan was freed on the real-time thread";
}
