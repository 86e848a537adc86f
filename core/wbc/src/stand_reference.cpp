#include "stride/wbc/stand_reference.hpp"

#include <algorithm>
#include <cmath>

namespace stride::wbc {
namespace {

// Min-jerk blend s(tau), tau in [0, 1], with its first two derivatives w.r.t. tau.
void minJerk(double tau, double* s, double* ds, double* dds) {
  tau = std::clamp(tau, 0.0, 1.0);
  const double t2 = tau * tau, t3 = t2 * tau;
  *s = t3 * (10.0 - 15.0 * tau + 6.0 * t2);
  *ds = 30.0 * t2 * (1.0 - tau) * (1.0 - tau);
  *dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau);
}

double yawOf(const Eigen::Quaterniond& q) {
  const Mat3 R = q.toRotationMatrix();
  return std::atan2(R(1, 0), R(0, 0));
}

}  // namespace

StandReference::StandReference(const robot::RobotDescription& d, const StandMotion& motion)
    : motion_(motion), mass_(d.totalMass()), foot_radius_(d.footRadius()) {
  nominal_height_ = motion.base_height_m > 0.0 ? motion.base_height_m : d.srbd().nominal_base_height;
  if (!(motion_.stand_up_duration_s > 0.0)) motion_.stand_up_duration_s = 1e-3;
}

void StandReference::start(double t0, const WbcState& s, const FootArray& feet) {
  t0_ = t0;
  start_pos_ = s.base_pos;
  start_quat_ = s.base_quat.normalized();
  feet_ = feet;
  Vec3 centre = Vec3::Zero();
  for (const Vec3& f : feet) centre += f / kNumLegs;
  yaw0_ = yawOf(start_quat_);
  target_pos_ = Vec3(centre.x(), centre.y(), centre.z() - foot_radius_ + nominal_height_);
  target_quat_ = Eigen::Quaterniond(Eigen::AngleAxisd(yaw0_, Vec3::UnitZ()));
  started_ = true;
}

void StandReference::sample(double t, WbcReference* ref) const {
  const double T = motion_.stand_up_duration_s;
  const double tau = (t - t0_) / T;
  double s, ds, dds;
  minJerk(tau, &s, &ds, &dds);
  const Vec3 dp = target_pos_ - start_pos_;
  ref->base_pos = start_pos_ + s * dp;
  ref->base_lin_vel = (ds / T) * dp;
  ref->base_lin_acc = (dds / (T * T)) * dp;
  // Orientation: slerp from the start to the level target, angular rates along its axis.
  const Eigen::Quaterniond q_delta = start_quat_.conjugate() * target_quat_;
  const Eigen::AngleAxisd aa(q_delta);
  const Vec3 axis_world = start_quat_ * aa.axis();
  ref->base_quat = start_quat_.slerp(s, target_quat_);
  ref->base_ang_vel = (aa.angle() * ds / T) * axis_world;
  ref->base_ang_acc = (aa.angle() * dds / (T * T)) * axis_world;

  const BaseSway& sw = motion_.sway;
  const double ts = t - sw.start_time_s;
  if (sw.active() && ts > 0.0 && (sw.duration_s <= 0.0 || ts < sw.duration_s)) {
    const double w = 2.0 * M_PI * sw.frequency_hz;
    const double sn = std::sin(w * ts), cs = std::cos(w * ts);
    const Vec3 left(-std::sin(yaw0_), std::cos(yaw0_), 0.0);
    ref->base_pos += sw.lateral_amplitude_m * sn * left + Vec3(0, 0, sw.height_amplitude_m * sn);
    ref->base_lin_vel += w * cs * (sw.lateral_amplitude_m * left + Vec3(0, 0, sw.height_amplitude_m));
    ref->base_lin_acc += -w * w * sn * (sw.lateral_amplitude_m * left + Vec3(0, 0, sw.height_amplitude_m));
    // R = Rz(yaw0 + psi) Ry(theta): omega = psi' z + theta' Rz y, alpha its derivative.
    const double psi = sw.yaw_amplitude_rad * sn, dpsi = sw.yaw_amplitude_rad * w * cs, ddpsi = -sw.yaw_amplitude_rad * w * w * sn;
    const double th = sw.pitch_amplitude_rad * sn, dth = sw.pitch_amplitude_rad * w * cs, ddth = -sw.pitch_amplitude_rad * w * w * sn;
    const Eigen::AngleAxisd yaw_rot(yaw0_ + psi, Vec3::UnitZ());
    ref->base_quat = Eigen::Quaterniond(yaw_rot * Eigen::AngleAxisd(th, Vec3::UnitY()));
    const Vec3 y_axis = yaw_rot * Vec3::UnitY();
    ref->base_ang_vel = dpsi * Vec3::UnitZ() + dth * y_axis;
    ref->base_ang_acc = ddpsi * Vec3::UnitZ() + ddth * y_axis + dth * dpsi * Vec3::UnitZ().cross(y_axis);
  }

  const double fz = mass_ * 9.81 / kNumLegs;
  for (size_t l = 0; l < static_cast<size_t>(kNumLegs); ++l) {
    ref->foot_pos[l] = feet_[l];
    ref->foot_vel[l].setZero();
    ref->foot_acc[l].setZero();
    ref->contact[l] = true;
    ref->foot_force[l] = Vec3(0.0, 0.0, fz);
    ref->contact_normal[l] = Vec3::UnitZ();
    ref->touchdown_speed[l] = 0.0;
  }
}

}  // namespace stride::wbc
