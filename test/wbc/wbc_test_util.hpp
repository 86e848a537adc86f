#pragma once
#include <stride/robot/robot_description.hpp>
#include <stride/wbc/controller_model.hpp>
#include <stride/wbc/types.hpp>

#include <random>

namespace stride::wbc::test {

inline const robot::RobotDescription& description() {
  static const robot::RobotDescription d =
      robot::RobotDescription::fromUrdfFile(robot::RobotDescription::defaultUrdfPath());
  return d;
}

// The nominal stance: joints nominal, level base at the nominal height, feet on z = radius.
inline WbcState nominalState() {
  WbcState s;
  s.q = description().nominalJoints();
  s.base_pos = Vec3(0.0, 0.0, description().srbd().nominal_base_height);
  s.foot_contact = {true, true, true, true};
  return s;
}

inline WbcState randomState(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  WbcState s = nominalState();
  for (int j = 0; j < kNumJoints; ++j) {
    s.q[j] += 0.3 * u(rng);
    s.qd[j] = 2.0 * u(rng);
  }
  s.base_pos += Vec3(0.1 * u(rng), 0.1 * u(rng), 0.05 * u(rng));
  s.base_quat = Eigen::Quaterniond(Eigen::AngleAxisd(0.3 * u(rng), Vec3::UnitZ()) *
                                   Eigen::AngleAxisd(0.2 * u(rng), Vec3::UnitY()) *
                                   Eigen::AngleAxisd(0.2 * u(rng), Vec3::UnitX()));
  s.base_lin_vel = Vec3(u(rng), u(rng), u(rng));
  s.base_ang_vel = Vec3(u(rng), u(rng), u(rng));
  return s;
}

// Integrates the configuration along the velocity for h seconds (base angular velocity in the
// base frame, like MuJoCo's free joint).
inline WbcState advance(const WbcState& s, double h) {
  WbcState n = s;
  n.base_pos += h * s.base_lin_vel;
  const Vec3 w = s.base_ang_vel * h;
  const double a = w.norm();
  const Eigen::Quaterniond dq = a > 0 ? Eigen::Quaterniond(Eigen::AngleAxisd(a, w / a)) : Eigen::Quaterniond::Identity();
  n.base_quat = (s.base_quat * dq).normalized();
  n.q += h * s.qd;
  return n;
}

inline DofVector velocityVector(const WbcState& s) {
  DofVector v;
  v << s.base_lin_vel, s.base_ang_vel, s.qd;
  return v;
}

}  // namespace stride::wbc::test
