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

template <size_t N>
bool within(const std::array<double, N>& a, double bound) {
  for (double v : a)
    if (!(std::abs(v) <= bound)) return false;
  return true;
}

bool unitish(const std::array<double, 4>& q, double tolerance) {
  const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  return std::abs(n - 1.0) <= tolerance;
}

bool inRange(const SensorFrame& f, const FrameRanges& r) {
  if (!(within(f.joint_pos, r.joint_pos) && within(f.joint_vel, r.joint_vel) && within(f.joint_tau, r.joint_tau) &&
        within(f.imu_gyro, r.gyro) && within(f.imu_acc, r.acc) && within(f.base_pos, r.base_pos) &&
        within(f.base_lin_vel, r.base_lin_vel) && within(f.base_ang_vel, r.base_ang_vel)))
    return false;
  if (!unitish(f.imu_quat, r.quat_norm_tolerance) || !unitish(f.base_quat, r.quat_norm_tolerance)) return false;
  for (double c : f.foot_contact_force)
    if (!(c >= 0.0 && c <= r.contact_force)) return false;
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
    case RejectReason::OutOfRange: return "out_of_range";
    case RejectReason::SeqJump: return "seq_jump";
    case RejectReason::TimeJump: return "time_jump";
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
  } else if (!inRange(f, options_.ranges)) {
    r = RejectReason::OutOfRange;
  } else if (have_last_ && f.seq == last_seq_) {
    r = RejectReason::Duplicate;
  } else if (have_last_ && f.seq < last_seq_) {
    r = RejectReason::OutOfOrder;
  } else if (have_last_ && options_.strict_sequence && f.seq != last_seq_ + 1) {
    r = RejectReason::UnexpectedSeq;
  } else if (have_last_ && f.seq > last_seq_ + options_.max_seq_jump) {
    r = RejectReason::SeqJump;
  } else if (have_last_ && f.utime < last_utime_) {
    r = RejectReason::TimeRegression;
  } else if (have_last_ && f.utime > last_utime_ + options_.max_utime_jump_us) {
    r = RejectReason::TimeJump;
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
