#include "stride/runtime/lcm_hal.hpp"

#include <stride/runtime/lcm_decode.hpp>

#include <lcm/lcm-cpp.hpp>
#include <stride_lcm/channels.hpp>
#include <stride_lcm/joint_command_t.hpp>
#include <stride_lcm/robot_state_t.hpp>

#include <sys/select.h>

#include <algorithm>
#include <cerrno>
#include <stdexcept>

namespace stride::runtime {

LcmHal::LcmHal(const std::string& url, const FrameCheckOptions& options, const RuntimeClock* clock)
    : lcm_(std::make_unique<lcm::LCM>(url)), clock_(clock), validator_(options) {
  if (!lcm_->good()) throw std::runtime_error("LCM could not start on '" + url + "'");
  if (!clock_) throw std::runtime_error("LcmHal needs a clock");
  // Raw subscription: decoding here lets a malformed message be counted instead of dropped.
  lcm_->subscribe(stride_lcm::channels::kState, &LcmHal::onState, this);
  stride_lcm::joint_command_t probe{};
  encode_buffer_.resize(static_cast<size_t>(probe.getEncodedSize()));
}

LcmHal::~LcmHal() = default;

void LcmHal::onState(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  stride_lcm::robot_state_t msg;
  if (decodeUntrusted(&msg, rbuf->data, static_cast<int>(rbuf->data_size)) < 0) {
    validator_.countMalformed();
    return;
  }
  SensorFrame f;
  f.seq = msg.seq;
  f.utime = msg.utime;
  std::copy(msg.joint_pos, msg.joint_pos + kHalJoints, f.joint_pos.begin());
  std::copy(msg.joint_vel, msg.joint_vel + kHalJoints, f.joint_vel.begin());
  std::copy(msg.joint_tau, msg.joint_tau + kHalJoints, f.joint_tau.begin());
  std::copy(msg.imu_quat, msg.imu_quat + 4, f.imu_quat.begin());
  std::copy(msg.imu_gyro, msg.imu_gyro + 3, f.imu_gyro.begin());
  std::copy(msg.imu_acc, msg.imu_acc + 3, f.imu_acc.begin());
  std::copy(msg.base_pos, msg.base_pos + 3, f.base_pos.begin());
  std::copy(msg.base_quat, msg.base_quat + 4, f.base_quat.begin());
  std::copy(msg.base_lin_vel, msg.base_lin_vel + 3, f.base_lin_vel.begin());
  std::copy(msg.base_ang_vel, msg.base_ang_vel + 3, f.base_ang_vel.begin());
  for (int i = 0; i < kHalLegs; ++i) {
    f.foot_contact[static_cast<size_t>(i)] = msg.foot_contact[i];
    f.foot_contact_force[static_cast<size_t>(i)] = msg.foot_contact_force[i];
  }
  f.received = clock_->now();
  if (!validator_.check(f, f.received, nullptr)) return;
  newest_ = f;
  have_new_ = true;
}

ReadStatus LcmHal::read(SensorFrame* frame, Nanos timeout) {
  const Nanos start = monotonicNow();
  have_new_ = false;
  for (;;) {
    if (stop_requested_) return ReadStatus::Stopped;
    // Drain whatever is already queued without waiting, then wait if nothing valid came.
    // Slices of at most 50 ms so a stop request is noticed.
    const Nanos elapsed = monotonicNow() - start;
    Nanos wait = have_new_ ? 0 : std::max<Nanos>(0, timeout - elapsed);
    wait = std::min<Nanos>(wait, 50000000);
    const int wait_ms = static_cast<int>((wait + 999999) / 1000000);
    const int r = lcm_->handleTimeout(have_new_ ? 0 : wait_ms);
    if (r < 0) throw std::runtime_error("LCM handle failed");
    if (r > 0) continue;
    if (have_new_) {
      *frame = newest_;
      return ReadStatus::Fresh;
    }
    if (monotonicNow() - start >= timeout) return ReadStatus::Timeout;
  }
}

bool LcmHal::write(const CommandFrame& c) {
  stride_lcm::joint_command_t msg;
  msg.utime = clock_->now() / 1000;
  msg.seq = ++command_seq_;
  msg.state_seq = c.state_seq;
  msg.mode = c.mode == CommandFrame::Mode::TorquePd ? stride_lcm::joint_command_t::MODE_TORQUE_PD
                                                    : stride_lcm::joint_command_t::MODE_DAMPING;
  std::copy(c.tau_ff.begin(), c.tau_ff.end(), msg.tau_ff);
  std::copy(c.q_des.begin(), c.q_des.end(), msg.q_des);
  std::copy(c.qd_des.begin(), c.qd_des.end(), msg.qd_des);
  std::copy(c.kp.begin(), c.kp.end(), msg.kp);
  std::copy(c.kd.begin(), c.kd.end(), msg.kd);
  HalCounters& k = validator_.counters();
  // Encoded into the buffer sized at construction: lcm-cpp's typed publish would allocate.
  const int size = msg.getEncodedSize();
  if (size > static_cast<int>(encode_buffer_.size()) || msg.encode(encode_buffer_.data(), 0, size) < 0 ||
      lcm_->publish(stride_lcm::channels::kCommand, encode_buffer_.data(), static_cast<unsigned>(size)) != 0) {
    ++k.write_errors;
    return false;
  }
  ++k.commands_sent;
  return true;
}

}  // namespace stride::runtime
