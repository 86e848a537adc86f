#include <stride/runtime/timing_recorder.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <thread>

using namespace stride::runtime;

TEST(TimingRecorder, KeepsOrderAcrossThreadsAndCountsDrops) {
  TimingRecorder rec("wbc", 2.5, 1024);
  const int kN = 200000;
  std::vector<TickSample> got;
  got.reserve(kN);
  std::thread producer([&] {
    for (int i = 0; i < kN; ++i) {
      TickSample s;
      s.tick = i;
      rec.record(s);
    }
  });
  while (producer.joinable()) {
    rec.drain(&got);
    if (rec.recorded() + rec.dropped() == kN) {
      producer.join();
      rec.drain(&got);
    }
  }
  EXPECT_EQ(static_cast<int64_t>(got.size()), rec.recorded());
  EXPECT_EQ(rec.recorded() + rec.dropped(), kN);
  for (size_t k = 1; k < got.size(); ++k) ASSERT_LT(got[k - 1].tick, got[k].tick) << "order lost at " << k;
}

TEST(TimingRecorder, FullRingDropsNewSamples) {
  TimingRecorder rec("mpc", 100.0, 4);  // holds 3
  for (int i = 0; i < 10; ++i) rec.record(TickSample{i, 0, 0, 0, false, 0, 0});
  std::vector<TickSample> got;
  EXPECT_EQ(rec.drain(&got), 3u);
  EXPECT_EQ(rec.dropped(), 7);
  EXPECT_EQ(got.front().tick, 0);
}

TEST(Distribution, NearestRankPercentiles) {
  std::vector<double> v;
  for (int i = 1; i <= 1000; ++i) v.push_back(i);
  v.push_back(NAN);
  const Distribution d = Distribution::of(v);
  EXPECT_EQ(d.count, 1000u);
  EXPECT_DOUBLE_EQ(d.p50, 500);
  EXPECT_DOUBLE_EQ(d.p99, 990);
  EXPECT_DOUBLE_EQ(d.p999, 999);
  EXPECT_DOUBLE_EQ(d.max, 1000);
  Log2Histogram h;
  h.add(0.0005);  // 0.5 us -> bin 0
  h.add(0.003);   // 3 us -> [2, 4) us, bin 2
  ASSERT_EQ(h.counts.size(), 3u);
  EXPECT_EQ(h.counts[0], 1);
  EXPECT_EQ(h.counts[2], 1);
}
