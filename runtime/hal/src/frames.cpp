#include "stride/runtime/hal.hpp"

#include <cmath>

namespace stride::runtime {
namespace {

template <size_t N>
bool finite(const std::array<double, N>& a) {
  for (double v : a)
    if (!std::isfinite(v)) return false;
  return true;
}

}  // namespace

const char* rejectReasonName(RejectReason r) {
  switch (r) {
    case RejectReason::Malformed: return "malformed";
    case RejectReason::NonFinite: return "non_finite";
    case RejectReason::Duplicate: return "duplicate";
    case RejectReason::OutOfOrder: return "out_of_order";
    case RejectReason::UnexpectedSeq: return "unexpected_seq";
    case RejectReason::TimeRegression: return "time_regression";
    case RejectReason::Stale: return "stale";
    case RejectReason::kCount: break;
  }
  return "unknown";
}

bool FrameValidator::check(const SensorFrame& f, Nanos now, RejectReason* reason) {
  RejectReason r = RejectReason::kCount;
  if (!(finite(f.joint_pos) && finite(f.joint_vel) && finite(f.joint_tau) && finite(f.imu_quat) &&
        finite(f.imu_gyro) && finite(f.imu_acc) && finite(f.base_pos) && finite(f.base_quat) &&
        finite(f.base_lin_vel) && finite(f.base_ang_vel) && finite(f.foot_contact_force))) {
    r = RejectReason::NonFinite;
  } else if (have_last_ && f.seq == last_seq_) {
    r = RejectReason::Duplicate;
  } else if (have_last_ && f.seq < last_seq_) {
    r = RejectReason::OutOfOrder;
  } else if (have_last_ && options_.strict_sequence && f.seq != last_seq_ + 1) {
    r = RejectReason::UnexpectedSeq;
  } else if (have_last_ && f.utime < last_utime_) {
    r = RejectReason::TimeRegression;
  } else if (options_.max_age > 0 && now - f.utime * 1000 > options_.max_age) {
    r = RejectReason::Stale;
  }
  if (r != RejectReason::kCount) {
    ++counters_.rejected[static_cast<int>(r)];
    if (reason) *reason = r;
    return false;
  }
  if (have_last_ && f.seq > last_seq_ + 1) counters_.seq_gaps += f.seq - last_seq_ - 1;
  have_last_ = true;
  last_seq_ = f.seq;
  last_utime_ = f.utime;
  ++counters_.accepted;
  return true;
}

}  // namespace stride::runtime
