// Runtime clocks and periodic tasks: lockstep releases depend on sim time alone.
#include <stride/runtime/clock.hpp>
#include <stride/runtime/periodic_task.hpp>

#include <gtest/gtest.h>

#include <atomic>
#include <mutex>
#include <thread>
#include <vector>

using namespace stride::runtime;

TEST(LockstepClock, SleepersWakeWhenSimTimeReachesThem) {
  LockstepClock clock;
  std::atomic<bool> woke{false};
  std::thread t([&] {
    EXPECT_TRUE(clock.sleepUntil(10000000));
    woke = true;
  });
  clock.advanceTo(5000000);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_FALSE(woke.load());
  clock.advanceTo(10000000);
  t.join();
  EXPECT_TRUE(woke.load());
  clock.advanceTo(1000);  // never backwards
  EXPECT_EQ(clock.now(), 10000000);
}

TEST(LockstepClock, StopReleasesSleepers) {
  LockstepClock clock;
  std::thread t([&] { EXPECT_FALSE(clock.sleepUntil(1000000000)); });
  std::this_thread::sleep_for(std::chrono::milliseconds(10));
  clock.stop();
  t.join();
}

TEST(SteadyClock, SleepsToAbsoluteDeadlines) {
  SteadyClock clock;
  const Nanos t0 = clock.now();
  Nanos deadline = t0;
  for (int i = 0; i < 20; ++i) {
    deadline += 2000000;
    ASSERT_TRUE(clock.sleepUntil(deadline));
    EXPECT_GE(clock.now(), deadline);
  }
  // 20 periods of 2 ms on absolute deadlines: lateness does not accumulate.
  EXPECT_LT(clock.now() - t0, 40000000 + 20000000);
}

TEST(PeriodicTask, LockstepReleasesFollowSimTime) {
  LockstepClock clock;
  std::mutex m;
  std::vector<Nanos> releases;
  TaskOptions o;
  o.name = "mpc";
  o.period = 100000000;  // 10 Hz
  o.first_release = 0;
  PeriodicTask task(o, &clock, [&](Nanos t) {
    std::lock_guard<std::mutex> lock(m);
    releases.push_back(t);
  });
  task.start();
  // Advance sim time by 2.5 ms ticks to 0.35 s: releases at 0, 0.1, 0.2, 0.3 s.
  for (Nanos t = 0; t <= 350000000; t += 2500000) {
    clock.advanceTo(t);
    std::this_thread::sleep_for(std::chrono::microseconds(50));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  clock.stop();
  task.stopAndJoin();
  std::lock_guard<std::mutex> lock(m);
  ASSERT_EQ(releases.size(), 4u);
  for (size_t i = 0; i < releases.size(); ++i) EXPECT_EQ(releases[i], static_cast<Nanos>(i) * 100000000);
  std::vector<TickSample> samples;
  task.timing().drain(&samples);
  EXPECT_EQ(samples.size(), 4u);
}

TEST(PeriodicTask, LockstepJoinMakesASlowTaskDeterministic) {
  // A 10 Hz task that takes 30 ms of wall time per release, driven by a fast lockstep loop: with
  // the join (latency one tick), the loop at tick k + 1 always sees the result of release k.
  LockstepClock clock;
  std::atomic<std::int64_t> result{-1};
  TaskOptions o;
  o.name = "mpc";
  o.period = 100000000;
  PeriodicTask task(o, &clock, [&](Nanos t) {
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    result.store(t);
  });
  task.start();
  const Nanos tick = 2500000;
  std::vector<std::int64_t> seen;
  for (Nanos t = 0; t <= 300000000; t += tick) {
    clock.advanceTo(t);
    ASSERT_TRUE(task.waitForReleasesUpTo(t - tick));
    seen.push_back(result.load());
  }
  clock.stop();
  task.stopAndJoin();
  // Tick 0: nothing yet; ticks 1..40 see release 0; 41..80 release 0.1 s; ...
  EXPECT_EQ(seen[0], -1);
  EXPECT_EQ(seen[1], 0);
  EXPECT_EQ(seen[40], 0);
  EXPECT_EQ(seen[41], 100000000);
  EXPECT_EQ(seen[81], 200000000);
  EXPECT_EQ(seen[120], 200000000);
  // A stopped task does not block.
  EXPECT_FALSE(task.waitForReleasesUpTo(1000000000));
}
