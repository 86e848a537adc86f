// The HAL's frame checks: each reject reason, counters, sequence gaps.
#include <stride/runtime/hal.hpp>

#include <gtest/gtest.h>

#include <cmath>

using namespace stride::runtime;

namespace {
SensorFrame frame(std::int64_t seq, std::int64_t utime) {
  SensorFrame f;
  f.seq = seq;
  f.utime = utime;
  return f;
}
}  // namespace

TEST(FrameValidator, AcceptsIncreasingFramesAndCountsGaps) {
  FrameValidator v(FrameCheckOptions{});
  RejectReason r;
  EXPECT_TRUE(v.check(frame(5, 100), 0, &r));
  EXPECT_TRUE(v.check(frame(6, 200), 0, &r));
  EXPECT_TRUE(v.check(frame(9, 300), 0, &r));
  EXPECT_EQ(v.counters().accepted, 3);
  EXPECT_EQ(v.counters().seq_gaps, 2);
  EXPECT_EQ(v.counters().rejectedTotal(), 0);
}

TEST(FrameValidator, RejectsEachFaultWithItsReason) {
  FrameValidator v(FrameCheckOptions{});
  RejectReason r;
  ASSERT_TRUE(v.check(frame(10, 1000), 0, &r));
  EXPECT_FALSE(v.check(frame(10, 1000), 0, &r));
  EXPECT_EQ(r, RejectReason::Duplicate);
  EXPECT_FALSE(v.check(frame(3, 100), 0, &r));
  EXPECT_EQ(r, RejectReason::OutOfOrder);
  EXPECT_FALSE(v.check(frame(11, 900), 0, &r));
  EXPECT_EQ(r, RejectReason::TimeRegression);
  SensorFrame nan = frame(12, 1100);
  nan.joint_vel[7] = std::nan("");
  EXPECT_FALSE(v.check(nan, 0, &r));
  EXPECT_EQ(r, RejectReason::NonFinite);
  SensorFrame inf = frame(12, 1100);
  inf.base_quat[2] = INFINITY;
  EXPECT_FALSE(v.check(inf, 0, &r));
  EXPECT_EQ(r, RejectReason::NonFinite);
  v.countMalformed();
  // Rejected frames did not move the sequence: 11 with a good time is still accepted.
  EXPECT_TRUE(v.check(frame(11, 1100), 0, &r));
  const HalCounters& c = v.counters();
  EXPECT_EQ(c.rejected[static_cast<int>(RejectReason::Duplicate)], 1);
  EXPECT_EQ(c.rejected[static_cast<int>(RejectReason::OutOfOrder)], 1);
  EXPECT_EQ(c.rejected[static_cast<int>(RejectReason::TimeRegression)], 1);
  EXPECT_EQ(c.rejected[static_cast<int>(RejectReason::NonFinite)], 2);
  EXPECT_EQ(c.rejected[static_cast<int>(RejectReason::Malformed)], 1);
  EXPECT_EQ(c.rejectedTotal(), 6);
  EXPECT_EQ(c.accepted, 2);
  EXPECT_STREQ(rejectReasonName(RejectReason::OutOfOrder), "out_of_order");
}

TEST(FrameValidator, StrictSequenceAndStaleness) {
  FrameCheckOptions o;
  o.strict_sequence = true;
  o.max_age = 5000000;  // 5 ms
  FrameValidator v(o);
  RejectReason r;
  ASSERT_TRUE(v.check(frame(1, 1000), 2000000, &r));   // age 1 ms
  EXPECT_FALSE(v.check(frame(3, 2000), 3000000, &r));  // skips 2
  EXPECT_EQ(r, RejectReason::UnexpectedSeq);
  EXPECT_FALSE(v.check(frame(2, 2000), 9000000, &r));  // 7 ms old
  EXPECT_EQ(r, RejectReason::Stale);
  EXPECT_TRUE(v.check(frame(2, 2000), 4000000, &r));
}

TEST(FrameValidator, OutOfRangeValuesAndJumpsAreRejected) {
  FrameValidator v(FrameCheckOptions{});
  RejectReason r;
  ASSERT_TRUE(v.check(frame(1, 2500), 0, &r));
  SensorFrame zero_quat = frame(2, 5000);
  zero_quat.base_quat = {0, 0, 0, 0};
  EXPECT_FALSE(v.check(zero_quat, 0, &r));
  EXPECT_EQ(r, RejectReason::OutOfRange);
  SensorFrame huge = frame(2, 5000);
  huge.joint_pos[4] = 1e200;
  EXPECT_FALSE(v.check(huge, 0, &r));
  EXPECT_EQ(r, RejectReason::OutOfRange);
  SensorFrame negative_force = frame(2, 5000);
  negative_force.foot_contact_force[2] = -5;
  EXPECT_FALSE(v.check(negative_force, 0, &r));
  EXPECT_EQ(r, RejectReason::OutOfRange);
  // A forged seq far ahead would make every real frame after it out of order: rejected.
  EXPECT_FALSE(v.check(frame(1 + 4001, 5000), 0, &r));
  EXPECT_EQ(r, RejectReason::SeqJump);
  EXPECT_FALSE(v.check(frame(2, 5000 + 10000001), 0, &r));
  EXPECT_EQ(r, RejectReason::TimeJump);
  // The real stream goes on.
  EXPECT_TRUE(v.check(frame(2, 5000), 0, &r));
  EXPECT_TRUE(v.check(frame(2 + 4000, 5000 + 10000000), 0, &r));  // at the bounds: accepted
  EXPECT_EQ(v.counters().rejected[static_cast<int>(RejectReason::OutOfRange)], 3);
  EXPECT_STREQ(rejectReasonName(RejectReason::SeqJump), "seq_jump");
}
