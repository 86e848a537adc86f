#include "simulator.hpp"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <cstring>

namespace stride::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;

robot::MujocoBuildOptions sceneOptions(const scenario::Scenario& s) {
  robot::MujocoBuildOptions o;
  o.floating_base = true;
  o.ground_plane = true;
  o.actuators = true;
  o.imu_sensors = true;
  for (const scenario::Box& b : s.boxes) {
    robot::TerrainBox t;
    t.center = robot::Vec3(b.center[0], b.center[1], b.center[2]);
    t.size = robot::Vec3(b.size[0], b.size[1], b.size[2]);
    t.yaw = b.yaw_deg * kPi / 180.0;
    o.boxes.push_back(t);
  }
  return o;
}

template <size_t N>
bool allFinite(const double (&a)[N]) {
  for (double v : a)
    if (!std::isfinite(v)) return false;
  return true;
}
template <size_t N>
bool allNonNegative(const double (&a)[N]) {
  for (double v : a)
    if (v < 0.0) return false;
  return true;
}

}  // namespace

const char* verdictName(CommandVerdict v) {
  switch (v) {
    case CommandVerdict::Accepted: return "accepted";
    case CommandVerdict::WrongStateSeq: return "wrong_state_seq";
    case CommandVerdict::OutOfOrder: return "out_of_order";
    case CommandVerdict::NonFinite: return "non_finite";
    case CommandVerdict::BadMode: return "bad_mode";
    case CommandVerdict::BadGain: return "bad_gain";
    case CommandVerdict::OutOfLimits: return "out_of_limits";
    case CommandVerdict::SeqJump: return "seq_jump";
  }
  return "?";
}

void rollPitchYaw(const double q[4], double* roll, double* pitch, double* yaw) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  *roll = std::atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y));
  *pitch = std::asin(std::clamp(2.0 * (w * y - z * x), -1.0, 1.0));
  *yaw = std::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z));
}

Simulator::Simulator(const robot::RobotDescription& description, const scenario::Scenario& scenario,
                     const SimOptions& options)
    : description_(description),
      scenario_(scenario),
      options_(options),
      model_(robot::MujocoModel::build(description, sceneOptions(scenario))),
      data_(model_.makeData()),
      noise_rng_(options.seed ? *options.seed : scenario.noise.seed) {
  if (options_.substeps < 1) throw std::invalid_argument("substeps must be >= 1");
  period_ = model_.model()->opt.timestep * options_.substeps;
  push_started_.assign(scenario_.pushes.size(), false);
  for (size_t b = 0; b < scenario_.boxes.size(); ++b) {
    const scenario::Box& box = scenario_.boxes[b];
    const double yaw = box.yaw_deg * kPi / 180.0;
    const double hx = 0.5 * (std::abs(std::cos(yaw)) * box.size[0] + std::abs(std::sin(yaw)) * box.size[1]);
    const double hy = 0.5 * (std::abs(std::sin(yaw)) * box.size[0] + std::abs(std::cos(yaw)) * box.size[1]);
    terrain_.push_back({model_.index().terrain_geoms[b], box.center[0] - hx, box.center[0] + hx, box.center[1] - hy,
                        box.center[1] + hy});
  }
  placeInitialPose();
  mj_forward(model_.model(), data_.get());
  digestQpos();
  updateState();
  updateFall();
}

void Simulator::placeInitialPose() {
  const mjModel* m = model_.model();
  mjData* d = data_.get();
  mj_resetData(m, d);
  robot::JointVector q = description_.nominalJoints();
  if (options_.initial == InitialPose::Crouch) {
    // Feet under the nominal footprint, base low: the knees fold (IK in the stance's branch).
    const double foot_z = -(options_.crouch_base_height - description_.footRadius());
    for (int leg = 0; leg < robot::kNumLegs; ++leg) {
      robot::Vec3 p = description_.srbd().nominal_foot_base[static_cast<size_t>(leg)];
      p.z() = foot_z;
      robot::LegJoints lq;
      if (!description_.inverseKinematics(leg, p, &lq, 1e-9))
        throw std::runtime_error("crouch pose: no IK solution for leg " + std::string(robot::kLegNames[leg]) +
                                 " at base height " + std::to_string(options_.crouch_base_height));
      q.segment<3>(3 * leg) = lq;
    }
  }
  const double yaw = scenario_.start.yaw_deg * kPi / 180.0;
  const Eigen::Quaterniond quat(Eigen::AngleAxisd(yaw, robot::Vec3::UnitZ()));
  const robot::Vec3 xy(scenario_.start.x, scenario_.start.y, 0.0);
  model_.setBase(d, xy, quat);
  model_.setJoints(d, q);
  mj_kinematics(m, d);
  // Lift the base until the lowest foot sphere rests on the terrain under it (others above or touching).
  double z = -1e9;
  const double r = description_.footRadius();
  for (int leg = 0; leg < robot::kNumLegs; ++leg) {
    const int g = model_.index().foot_geom[static_cast<size_t>(leg)];
    const double* p = d->geom_xpos + 3 * g;
    z = std::max(z, scenario::terrainHeight(scenario_, p[0], p[1]) + r - p[2]);
  }
  model_.setBase(d, robot::Vec3(xy.x(), xy.y(), z + 1e-4), quat);
  updateActiveTerrain();
  damping_ = true;
  tau_.setZero();
}

CommandVerdict Simulator::validate(const stride_lcm::joint_command_t& c, std::int64_t min_state_seq,
                                   std::int64_t max_state_seq) const {
  if (c.state_seq < min_state_seq || c.state_seq > max_state_seq) return CommandVerdict::WrongStateSeq;
  if (has_cmd_seq_ && c.seq <= last_cmd_seq_) return CommandVerdict::OutOfOrder;
  if (options_.debug_skip_value_checks) return CommandVerdict::Accepted;
  if (c.mode != stride_lcm::joint_command_t::MODE_DAMPING && c.mode != stride_lcm::joint_command_t::MODE_TORQUE_PD)
    return CommandVerdict::BadMode;
  if (!allFinite(c.tau_ff) || !allFinite(c.q_des) || !allFinite(c.qd_des) || !allFinite(c.kp) || !allFinite(c.kd))
    return CommandVerdict::NonFinite;
  if (!allNonNegative(c.kp) || !allNonNegative(c.kd)) return CommandVerdict::BadGain;
  for (int i = 0; i < robot::kNumJoints; ++i) {
    const robot::JointLimits& lim =
        description_.leg(i / robot::kJointsPerLeg).limits[static_cast<size_t>(i % robot::kJointsPerLeg)];
    if (std::abs(c.tau_ff[i]) > options_.torque_limit || c.kp[i] > options_.max_kp || c.kd[i] > options_.max_kd ||
        std::abs(c.qd_des[i]) > options_.qd_max)
      return CommandVerdict::OutOfLimits;
    if (c.kp[i] > 0.0 && (c.q_des[i] < lim.lower - options_.q_margin || c.q_des[i] > lim.upper + options_.q_margin))
      return CommandVerdict::OutOfLimits;
  }
  // Last, so a command that is bad in its values is counted for them.
  if (has_cmd_seq_ && c.seq > last_cmd_seq_ + options_.max_seq_jump) return CommandVerdict::SeqJump;
  return CommandVerdict::Accepted;
}

CommandVerdict Simulator::accept(const stride_lcm::joint_command_t& c, std::int64_t min_state_seq,
                                 std::int64_t max_state_seq) {
  const CommandVerdict v = validate(c, min_state_seq, max_state_seq);
  if (v != CommandVerdict::Accepted) return v;
  last_cmd_seq_ = c.seq;
  has_cmd_seq_ = true;
  if (delay_ticks_ > 0) {
    delayed_.push_back(c);
    return v;
  }
  cmd_ = c;
  damping_ = c.mode == stride_lcm::joint_command_t::MODE_DAMPING;
  return v;
}

void Simulator::holdDamping() { damping_ = true; }

void Simulator::computeTorques() {
  const robot::JointVector q = model_.jointPositions(data_.get());
  const robot::JointVector qd = model_.jointVelocities(data_.get());
  for (int i = 0; i < robot::kNumJoints; ++i) {
    double tau = 0.0;
    if (damping_)
      tau = -options_.damping_kd * qd[i];
    else
      tau = cmd_.tau_ff[i] + cmd_.kp[i] * (cmd_.q_des[i] - q[i]) + cmd_.kd[i] * (cmd_.qd_des[i] - qd[i]);
    tau = std::clamp(tau, -options_.torque_limit, options_.torque_limit);
    tau_[i] = tau;
    data_->ctrl[model_.index().actuator_id[static_cast<size_t>(i)]] = tau;
  }
}

void Simulator::applyPushes(double t) {
  double f[3] = {0, 0, 0};
  for (size_t k = 0; k < scenario_.pushes.size(); ++k) {
    const scenario::Push& p = scenario_.pushes[k];
    if (t >= p.at_s && t < p.at_s + p.duration_s) {
      for (int a = 0; a < 3; ++a) f[a] += p.force_n[static_cast<size_t>(a)];
      if (!push_started_[k]) {
        push_started_[k] = true;
        ++pushes_applied_;
      }
    }
  }
  // xfrc_applied acts at the body's centre of mass, world frame.
  double* x = data_->xfrc_applied + 6 * model_.index().base_body;
  for (int a = 0; a < 3; ++a) x[a] = f[a];
}

void Simulator::updateActiveTerrain() {
  mjModel* m = model_.model();
  const double* qp = data_->qpos + model_.index().base_qpos_adr;
  const double r2 = options_.terrain_activation_radius * options_.terrain_activation_radius;
  for (const TerrainFootprint& t : terrain_) {
    const double dx = std::max({t.min_x - qp[0], 0.0, qp[0] - t.max_x});
    const double dy = std::max({t.min_y - qp[1], 0.0, qp[1] - t.max_y});
    const bool active = dx * dx + dy * dy <= r2;
    m->geom_contype[t.geom] = active ? robot::kTerrainContype : 0;
    m->geom_conaffinity[t.geom] = active ? robot::kTerrainConaffinity : 0;
  }
}

void Simulator::tick() {
  // Delayed commands that are due now: the newest of them is applied.
  bool matured = false;
  while (!delayed_.empty() && delayed_.front().state_seq <= seq_ - delay_ticks_) {
    cmd_ = delayed_.front();
    delayed_.pop_front();
    matured = true;
  }
  if (matured) {
    damping_ = cmd_.mode == stride_lcm::joint_command_t::MODE_DAMPING;
    ++commands_delayed_;
  }
  updateActiveTerrain();
  const mjModel* m = model_.model();
  const double dt = m->opt.timestep;
  for (int k = 0; k < options_.substeps; ++k) {
    // Time from the integer step count: no drift from summing 0.0005.
    applyPushes(static_cast<double>(seq_ * options_.substeps + k) * dt);
    computeTorques();
    mj_step(m, data_.get());
  }
  ++seq_;
  data_->time = static_cast<double>(seq_ * options_.substeps) * dt;  // exact, no summed round-off
  // Sensors and contacts of the new state (mj_step leaves them from before its integration).
  mj_forward(m, data_.get());
  digestQpos();
  updateState();
  updateFall();
}

void Simulator::digestQpos() {
  const mjModel* m = model_.model();
  const auto* bytes = reinterpret_cast<const unsigned char*>(data_->qpos);
  const size_t n = sizeof(double) * static_cast<size_t>(m->nq);
  for (size_t i = 0; i < n; ++i) {
    digest_ ^= bytes[i];
    digest_ *= 0x100000001b3ull;  // FNV-1a 64 prime
  }
}

void Simulator::updateState() {
  const mjModel* m = model_.model();
  const mjData* d = data_.get();
  const auto& ix = model_.index();
  stride_lcm::robot_state_t& s = state_;
  s.utime = seq_ * static_cast<std::int64_t>(std::llround(period_ * 1e6));
  s.seq = seq_;
  const bool noisy = options_.noise && scenario_.noise.enabled;
  const scenario::Noise& nz = scenario_.noise;
  auto draw = [&](double std_dev) { return noisy ? std_dev * noise_rng_.normal() : 0.0; };
  const robot::JointVector q = model_.jointPositions(d), qd = model_.jointVelocities(d);
  for (int i = 0; i < robot::kNumJoints; ++i) s.joint_pos[i] = q[i] + draw(nz.joint_pos_std);
  for (int i = 0; i < robot::kNumJoints; ++i) s.joint_vel[i] = qd[i] + draw(nz.joint_vel_std);
  for (int i = 0; i < robot::kNumJoints; ++i) s.joint_tau[i] = tau_[i];

  const double* sq = d->sensordata + ix.imu_quat_adr;
  Eigen::Quaterniond imu(sq[0], sq[1], sq[2], sq[3]);
  const double qs = nz.imu_quat_std_deg * kPi / 180.0;
  const robot::Vec3 rot_noise(draw(qs), draw(qs), draw(qs));
  if (rot_noise.norm() > 0.0) imu = imu * Eigen::Quaterniond(Eigen::AngleAxisd(rot_noise.norm(), rot_noise.normalized()));
  imu.normalize();
  s.imu_quat[0] = imu.w();
  s.imu_quat[1] = imu.x();
  s.imu_quat[2] = imu.y();
  s.imu_quat[3] = imu.z();
  for (int a = 0; a < 3; ++a) s.imu_gyro[a] = d->sensordata[ix.imu_gyro_adr + a] + draw(nz.gyro_std);
  for (int a = 0; a < 3; ++a) s.imu_acc[a] = d->sensordata[ix.imu_acc_adr + a] + draw(nz.acc_std);

  const double* qp = d->qpos + ix.base_qpos_adr;
  const double* qv = d->qvel + ix.base_dof_adr;
  for (int a = 0; a < 3; ++a) s.base_pos[a] = qp[a];
  const double qn = std::sqrt(qp[3] * qp[3] + qp[4] * qp[4] + qp[5] * qp[5] + qp[6] * qp[6]);
  for (int a = 0; a < 4; ++a) s.base_quat[a] = qp[3 + a] / qn;
  for (int a = 0; a < 3; ++a) s.base_lin_vel[a] = qv[a];      // world frame (free joint)
  for (int a = 0; a < 3; ++a) s.base_ang_vel[a] = qv[3 + a];  // base frame (free joint)

  double normal[robot::kNumLegs] = {0, 0, 0, 0};
  for (int c = 0; c < d->ncon; ++c) {
    const mjContact& con = d->contact[c];
    for (int leg = 0; leg < robot::kNumLegs; ++leg) {
      const int fg = ix.foot_geom[static_cast<size_t>(leg)];
      const int other = con.geom1 == fg ? con.geom2 : (con.geom2 == fg ? con.geom1 : -1);
      if (other < 0 || ix.isRobotGeom(m, other)) continue;
      mjtNum f[6];
      mj_contactForce(m, d, c, f);
      normal[leg] += f[0];
    }
  }
  for (int leg = 0; leg < robot::kNumLegs; ++leg) {
    s.foot_contact_force[leg] = normal[leg];
    s.foot_contact[leg] = normal[leg] > options_.contact_force_threshold;
  }
}

void Simulator::updateFall() {
  if (fall_.fell) return;
  const mjModel* m = model_.model();
  const mjData* d = data_.get();
  const auto& ix = model_.index();
  const double* qp = d->qpos + ix.base_qpos_adr;
  double roll = 0, pitch = 0, yaw = 0;
  rollPitchYaw(qp + 3, &roll, &pitch, &yaw);
  std::string reason;
  if (qp[2] - scenario::terrainHeight(scenario_, qp[0], qp[1]) < 0.25) reason = "base_low";
  if (reason.empty() && (std::abs(roll) > kPi / 3 || std::abs(pitch) > kPi / 3)) reason = "tilt";
  for (int c = 0; reason.empty() && c < d->ncon; ++c) {
    const mjContact& con = d->contact[c];
    const bool r1 = ix.isRobotGeom(m, con.geom1), r2 = ix.isRobotGeom(m, con.geom2);
    if (r1 == r2) continue;  // terrain-terrain cannot happen; robot-robot is off
    const int robot_geom = r1 ? con.geom1 : con.geom2;
    if (!ix.isFootGeom(robot_geom)) {
      const char* name = mj_id2name(m, mjOBJ_GEOM, robot_geom);
      reason = std::string("body_contact:") + (name ? name : std::to_string(robot_geom).c_str());
      const int other = r1 ? con.geom2 : con.geom1;
      const char* other_name = mj_id2name(m, mjOBJ_GEOM, other);
      fall_.contact_with = other_name ? other_name : std::to_string(other);
      for (int k = 0; k < 3; ++k) fall_.contact_pos[k] = con.pos[k];
    }
  }
  if (!reason.empty()) {
    fall_.fell = true;
    fall_.reason = reason;
    fall_.time_s = simTime();
  }
}

}  // namespace stride::sim
