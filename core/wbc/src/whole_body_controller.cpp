#include "stride/wbc/whole_body_controller.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace stride::wbc {
namespace {

// Rotation vector of R (angle * axis), robust near 0 and pi.
Vec3 logMap(const Mat3& R) {
  Eigen::AngleAxisd aa(R);
  double angle = aa.angle();
  Vec3 axis = aa.axis();
  if (angle > M_PI) angle -= 2.0 * M_PI;
  return angle * axis;
}

}  // namespace

WholeBodyController::WholeBodyController(const robot::RobotDescription& description,
                                         std::unique_ptr<ControllerModel> model, const WbcGains& gains, double dt)
    : model_(std::move(model)),
      gains_(gains),
      dt_(dt),
      contacts_(gains),
      qp_(kNumQpVariables, kNumEqualities, kNumInequalities, gains.qp_max_iter, gains.qp_max_iter_in, gains.qp_eps_abs) {
  if (!model_) throw ControllerModelError("whole-body controller: no model given");
  if (!(dt > 0.0)) throw ControllerModelError("whole-body controller: control period must be > 0");
  const JointVector urdf_limits = description.torqueLimits();
  for (int j = 0; j < kNumJoints; ++j) {
    const double lim = urdf_limits[j] > 0.0 ? std::min(urdf_limits[j], gains_.torque_limit) : gains_.torque_limit;
    torque_limit_[j] = lim;
  }
  q_lower_ = description.lowerLimits();
  q_upper_ = description.upperLimits();
  if (!(gains_.max_joint_speed_target > 0.0)) throw ControllerModelError("whole-body controller: max_joint_speed_target must be > 0");
  qd_limit_.setConstant(gains_.max_joint_speed_target);
  if (!(gains_.knee_guard_start_rad > gains_.knee_guard_full_rad && gains_.knee_guard_full_rad >= 0.0))
    throw ControllerModelError("whole-body controller: knee guard needs start > full >= 0 rad");
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const double q = description.nominalJoints()[3 * leg + 2];
    if (std::abs(q) < gains_.knee_guard_start_rad)
      throw ControllerModelError("whole-body controller: nominal knee angle of leg " + std::to_string(leg) +
                                 " is inside the knee guard");
    knee_side_[static_cast<size_t>(leg)] = q > 0.0 ? 1.0 : -1.0;
  }
  reset();
}

void WholeBodyController::reset() {
  contacts_.reset();
  qp_.requestSetup();
  have_good_tau_ = false;
  last_stance_.fill(false);
  out_ = WbcOutput{};
}

const WbcOutput& WholeBodyController::tick(const WbcState& state, const WbcReference& reference) {
  buildProblem(state, reference);
  solveProblem();
  return extractOutput();
}

void WholeBodyController::buildProblem(const WbcState& state, const WbcReference& reference) {
  state_ = state;
  ref_ = reference;
  model_->update(state_);
  const ControllerModel& m = *model_;

  FootArray foot_pos;
  for (int leg = 0; leg < kNumLegs; ++leg) foot_pos[static_cast<size_t>(leg)] = m.footPosition(leg);
  contacts_.update(state_.time, state_.foot_contact, foot_pos, &ref_);

  ContactFlags stance;
  for (int leg = 0; leg < kNumLegs; ++leg) stance[static_cast<size_t>(leg)] = contacts_.stance(leg);
  if (gains_.reinit_on_contact_change && stance != last_stance_) qp_.requestSetup();
  last_stance_ = stance;
  out_.stance = stance;

  Eigen::MatrixXd& H = qp_.H;
  Eigen::VectorXd& g = qp_.g;
  Eigen::MatrixXd& A = qp_.A;
  Eigen::VectorXd& b = qp_.b;
  Eigen::MatrixXd& C = qp_.C;
  Eigen::VectorXd& l = qp_.l;
  Eigen::VectorXd& u = qp_.u;
  H.setZero();
  g.setZero();
  A.setZero();
  b.setZero();
  C.setZero();

  // --- objectives -------------------------------------------------------------------------
  const Mat3 R = state_.base_quat.normalized().toRotationMatrix();
  const Vec3 omega_world = R * state_.base_ang_vel;
  const Vec3 a_base = ref_.base_lin_acc + gains_.base_pos_kp * (ref_.base_pos - state_.base_pos) +
                      gains_.base_pos_kd * (ref_.base_lin_vel - state_.base_lin_vel);
  const Mat3 R_ref = ref_.base_quat.normalized().toRotationMatrix();
  const Vec3 rot_err = logMap(R_ref * R.transpose());
  const Vec3 alpha_world = ref_.base_ang_acc + gains_.base_rot_kp * rot_err +
                           gains_.base_rot_kd * (ref_.base_ang_vel - omega_world);
  // qdd[0:3] is the world linear acceleration of the base origin; qdd[3:6] the base-frame
  // angular acceleration, whose world value is R qdd[3:6].
  H.block<3, 3>(0, 0).diagonal().array() += gains_.w_base_lin;
  g.segment<3>(0) -= gains_.w_base_lin * a_base;
  H.block<3, 3>(3, 3).diagonal().array() += gains_.w_base_rot;
  g.segment<3>(3) -= gains_.w_base_rot * (R.transpose() * alpha_world);

  for (int leg = 0; leg < kNumLegs; ++leg) {
    const size_t li = static_cast<size_t>(leg);
    const int fc = kNumDofs + 3 * leg;
    if (!stance[li]) {
      const FootJacobian& J = m.footJacobian(leg);
      const Vec3 a_foot = ref_.foot_acc[li] + gains_.swing_kp * (ref_.foot_pos[li] - m.footPosition(leg)) +
                          gains_.swing_kd * (ref_.foot_vel[li] - m.footVelocity(leg)) - m.footJdotQd(leg);
      H.topLeftCorner<kNumDofs, kNumDofs>().noalias() += gains_.w_swing * (J.transpose() * J);
      g.head<kNumDofs>().noalias() -= gains_.w_swing * (J.transpose() * a_foot);
    }
    H.block<3, 3>(fc, fc).diagonal().array() += gains_.w_force;
    if (stance[li]) g.segment<3>(fc) -= gains_.w_force * ref_.foot_force[li];
  }
  H.topLeftCorner<kNumDofs, kNumDofs>().diagonal().array() += gains_.w_qdd_reg;
  bool guarded = false;
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const int j = 6 + 3 * leg + 2;  // the knee's qdd index
    const double side = knee_side_[static_cast<size_t>(leg)];
    const double depth = side * state_.q[3 * leg + 2];  // > 0 on the nominal side
    if (depth >= gains_.knee_guard_start_rad) continue;
    const double fade = std::min(1.0, (gains_.knee_guard_start_rad - depth) /
                                          (gains_.knee_guard_start_rad - gains_.knee_guard_full_rad));
    const double target = side * gains_.knee_guard_kp * (gains_.knee_guard_start_rad - depth) -
                          gains_.knee_guard_kd * state_.qd[3 * leg + 2];
    H(j, j) += fade * gains_.w_knee_guard;
    g[j] -= fade * gains_.w_knee_guard * target;
    guarded = true;
  }
  if (guarded) ++knee_guard_ticks_;

  // --- equalities -------------------------------------------------------------------------
  const MassMatrix& M = m.massMatrix();
  const DofVector& h = m.bias();
  A.block<6, kNumDofs>(0, 0) = M.topRows<6>();
  b.head<6>() = -h.head<6>();
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const size_t li = static_cast<size_t>(leg);
    const int fc = kNumDofs + 3 * leg;
    const int row = 6 + 3 * leg;
    const FootJacobian& J = m.footJacobian(leg);
    A.block<6, 3>(0, fc) = -J.leftCols<6>().transpose();
    if (stance[li]) {
      A.block<3, kNumDofs>(row, 0) = J;
      b.segment<3>(row) = -m.footJdotQd(leg);
    } else {
      A.block<3, 3>(row, fc).setIdentity();
    }
  }

  // --- inequalities -----------------------------------------------------------------------
  // One-sided rows get a finite far bound: with 1e10 and beyond ProxQP's infeasibility test
  // (bounds times dual values) reported false PRIMAL_INFEASIBLE in tests; 1e5 N is far
  // beyond any pyramid row value (|row . F| <= (1 + mu) sqrt(3) max_normal_force).
  constexpr double kInf = 1e5;
  const double mu = gains_.friction_coeff;
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const size_t li = static_cast<size_t>(leg);
    const int fc = kNumDofs + 3 * leg;
    const int row = kFrictionRowsPerLeg * leg;
    Vec3 n = ref_.contact_normal[li];
    n = n.squaredNorm() > 1e-12 ? n.normalized() : Vec3::UnitZ();
    Vec3 t1 = (std::abs(n.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY()).cross(n).normalized();
    const Vec3 t2 = n.cross(t1);
    t1 = t2.cross(n);
    // |f.t1| + |f.t2| <= mu f.n: MuJoCo's pyramidal cone (edges n +- mu_sim t_i) has this
    // diamond section, so with mu below the sim's 0.8 the forces are ones the ground gives. The
    // box |f.t_i| <= mu f.n it replaced reaches mu sqrt(2) on the diagonals: stance feet slid
    // 6-14 cm under (-65, -74, 117) N while a swing's reference jumped at a plan switch.
    C.block<1, 3>(row + 0, fc) = (t1 + t2 - mu * n).transpose();
    C.block<1, 3>(row + 1, fc) = (t1 - t2 - mu * n).transpose();
    C.block<1, 3>(row + 2, fc) = (-t1 + t2 - mu * n).transpose();
    C.block<1, 3>(row + 3, fc) = (-t1 - t2 - mu * n).transpose();
    C.block<1, 3>(row + 4, fc) = n.transpose();
    for (int k = 0; k < 4; ++k) {
      l[row + k] = -kInf;
      u[row + k] = 0.0;
    }
    l[row + 4] = stance[li] ? gains_.min_normal_force : 0.0;
    u[row + 4] = gains_.max_normal_force;
  }
  const int trow = kFrictionRowsPerLeg * kNumLegs;
  C.block<kNumJoints, kNumDofs>(trow, 0) = M.bottomRows<kNumJoints>();
  for (int leg = 0; leg < kNumLegs; ++leg) {
    C.block<kNumJoints, 3>(trow, kNumDofs + 3 * leg) = -m.footJacobian(leg).rightCols<kNumJoints>().transpose();
  }
  l.segment<kNumJoints>(trow) = -torque_limit_ - h.tail<kNumJoints>();
  u.segment<kNumJoints>(trow) = torque_limit_ - h.tail<kNumJoints>();
}

bool WholeBodyController::solveProblem() {
  solved_ = qp_.solve();
  if (!solved_) ++failed_solves_;
  return solved_;
}

const WbcOutput& WholeBodyController::extractOutput() {
  const ControllerModel& m = *model_;
  out_.solved = solved_;
  out_.iterations = qp_.iterations();
  out_.primal_residual = qp_.primalResidual();
  const Eigen::VectorXd& x = qp_.x();
  bool usable = solved_ && x.allFinite();
  if (usable) {
    out_.qdd = x.head<kNumDofs>();
    JointVector tau = m.massMatrix().bottomRows<kNumJoints>() * out_.qdd + m.bias().tail<kNumJoints>();
    for (int leg = 0; leg < kNumLegs; ++leg) {
      const Vec3 f = x.segment<3>(kNumDofs + 3 * leg);
      out_.force[static_cast<size_t>(leg)] = f;
      tau.noalias() -= m.footJacobian(leg).rightCols<kNumJoints>().transpose() * f;
    }
    out_.tau = tau.cwiseMax(-torque_limit_).cwiseMin(torque_limit_);
    last_good_tau_ = out_.tau;
    have_good_tau_ = true;
    out_.fallback = false;
  } else {
    // Keep the last good torques for this tick; the runtime watches the fallback count.
    ++fallbacks_;
    out_.fallback = true;
    out_.qdd.setZero();
    out_.tau = have_good_tau_ ? last_good_tau_ : JointVector::Zero();
  }
  const auto qdd_j = out_.qdd.tail<kNumJoints>();
  // A joint pushed past its range or speed (a fall, a kick) must not take its targets along: the
  // robot side rejects such a command, and lockstep then waits out its timeout and damps.
  const JointVector q_next = state_.q + dt_ * state_.qd + 0.5 * dt_ * dt_ * qdd_j;
  const JointVector qd_next = state_.qd + dt_ * qdd_j;
  out_.q_des = q_next.cwiseMax(q_lower_).cwiseMin(q_upper_);
  out_.qd_des = qd_next.cwiseMax(-qd_limit_).cwiseMin(qd_limit_);
  out_.joint_target_clamped = (out_.q_des.array() != q_next.array()).any() || (out_.qd_des.array() != qd_next.array()).any();
  if (out_.joint_target_clamped) ++joint_target_clamps_;
  out_.kp.setConstant(gains_.joint_kp);
  out_.kd.setConstant(gains_.joint_kd);
  return out_;
}

}  // namespace stride::wbc
