#include "stride/wbc/controller_model.hpp"

#include <mujoco/mujoco.h>

#include <fstream>

namespace stride::wbc {
namespace {

[[noreturn]] void fail(const std::string& what) { throw ControllerModelError("controller model: " + what); }

}  // namespace

std::unique_ptr<ControllerModel> ControllerModel::fromUrdfFile(const std::string& urdf_path) {
  {
    std::ifstream f(urdf_path);
    if (!f) fail("cannot open URDF '" + urdf_path + "'");
  }
  try {
    return build(robot::RobotDescription::fromUrdfFile(urdf_path));
  } catch (const robot::RobotDescriptionError& e) {
    fail(e.what());
  }
}

std::unique_ptr<ControllerModel> ControllerModel::build(const robot::RobotDescription& description,
                                                        robot::MujocoBuildOptions options) {
  options.floating_base = true;
  options.ground_plane = false;
  options.boxes.clear();
  options.actuators = false;
  options.imu_sensors = false;
  std::unique_ptr<ControllerModel> cm(new ControllerModel());
  try {
    cm->mujoco_ = std::make_unique<robot::MujocoModel>(robot::MujocoModel::build(description, options));
  } catch (const std::exception& e) {
    fail(e.what());
  }
  cm->model_ = cm->mujoco_->model();
  mjModel* m = cm->model_;
  const std::string urdf_path = description.urdfPath();
  m->opt.disableflags |= mjDSBL_CONTACT | mjDSBL_CONSTRAINT;
  cm->data_ptr_ = cm->mujoco_->makeData();
  cm->data_ = cm->data_ptr_.get();
  if (m->nv != kNumDofs || m->nq != kNumDofs + 1) {
    fail("expected 18 dofs (free base + 12 joints), the model has nv = " + std::to_string(m->nv));
  }
  if (m->jnt_type[0] != mjJNT_FREE) fail("the first joint is not the free base joint");
  cm->base_qpos_ = m->jnt_qposadr[0];
  cm->base_dof_ = m->jnt_dofadr[0];
  for (int j = 0; j < kNumJoints; ++j) {
    const std::string jn = robot::RobotDescription::jointName(j);
    int id = mj_name2id(m, mjOBJ_JOINT, jn.c_str());
    if (id < 0) fail("joint '" + jn + "' not found in '" + urdf_path + "'");
    cm->joint_qpos_[static_cast<size_t>(j)] = m->jnt_qposadr[id];
    cm->joint_dof_[static_cast<size_t>(j)] = m->jnt_dofadr[id];
  }
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const std::string fn = robot::RobotDescription::footName(leg);
    int id = mj_name2id(m, mjOBJ_BODY, fn.c_str());
    if (id < 0) fail("foot body '" + fn + "' not found in '" + urdf_path + "'");
    cm->foot_body_[static_cast<size_t>(leg)] = id;
  }
  for (int i = 0; i < 6; ++i) cm->stride_to_mj_dof_[static_cast<size_t>(i)] = cm->base_dof_ + i;
  for (int j = 0; j < kNumJoints; ++j) cm->stride_to_mj_dof_[static_cast<size_t>(6 + j)] = cm->joint_dof_[static_cast<size_t>(j)];
  cm->total_mass_ = 0.0;
  for (int b = 0; b < m->nbody; ++b) cm->total_mass_ += m->body_mass[b];
  cm->gravity_ = mju_norm3(m->opt.gravity);
  cm->full_m_.reset(new double[static_cast<size_t>(m->nv * m->nv)]);
  cm->jacp_.reset(new double[static_cast<size_t>(3 * m->nv)]);
  cm->jacr_.reset(new double[static_cast<size_t>(3 * m->nv)]);
  return cm;
}

ControllerModel::~ControllerModel() = default;

void ControllerModel::update(const WbcState& s) {
  mjModel* m = model_;
  mjData* d = data_;
  const int nv = m->nv;
  double* qpos = d->qpos;
  double* qvel = d->qvel;
  for (int i = 0; i < 3; ++i) qpos[base_qpos_ + i] = s.base_pos[i];
  qpos[base_qpos_ + 3] = s.base_quat.w();
  qpos[base_qpos_ + 4] = s.base_quat.x();
  qpos[base_qpos_ + 5] = s.base_quat.y();
  qpos[base_qpos_ + 6] = s.base_quat.z();
  mju_normalize4(qpos + base_qpos_ + 3);
  for (int i = 0; i < 3; ++i) {
    qvel[base_dof_ + i] = s.base_lin_vel[i];
    qvel[base_dof_ + 3 + i] = s.base_ang_vel[i];
  }
  for (int j = 0; j < kNumJoints; ++j) {
    qpos[joint_qpos_[static_cast<size_t>(j)]] = s.q[j];
    qvel[joint_dof_[static_cast<size_t>(j)]] = s.qd[j];
  }
  // Position and velocity stages only: kinematics, composite inertia (qM), and the bias forces
  // qfrc_bias = RNE with zero acceleration. Contacts and constraints are disabled in this model.
  mj_fwdPosition(m, d);
  mj_fwdVelocity(m, d);
  mj_fullM(m, full_m_.get(), d->qM);
  for (int r = 0; r < kNumDofs; ++r) {
    const int mr = stride_to_mj_dof_[static_cast<size_t>(r)];
    bias_[r] = d->qfrc_bias[mr];
    for (int c = 0; c < kNumDofs; ++c) mass_(r, c) = full_m_[static_cast<size_t>(mr * nv + stride_to_mj_dof_[static_cast<size_t>(c)])];
  }
  // Jdot*qd of each foot point: its classical acceleration when qacc = 0. mj_rnePostConstraint
  // gives the world body an acceleration of -gravity, which is removed again below.
  mju_zero(d->qacc, nv);
  mj_rnePostConstraint(m, d);
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const size_t l = static_cast<size_t>(leg);
    const int body = foot_body_[l];
    mj_jac(m, d, jacp_.get(), jacr_.get(), d->xpos + 3 * body, body);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < kNumDofs; ++c) foot_jac_[l](r, c) = jacp_[static_cast<size_t>(r * nv + stride_to_mj_dof_[static_cast<size_t>(c)])];
    }
    // Classical acceleration of the foot point from the body's com-based spatial acceleration
    // and velocity (about c = subtree_com of the root): a_p = a_c + alpha x r + omega x v_p,
    // v_p = v_c + omega x r, r = p - c. Done by hand because mj_objectAcceleration of MuJoCo
    // 2.2 disagreed with finite differences on massless foot bodies (see the test).
    const double* cacc = d->cacc + 6 * body;
    const double* cvel = d->cvel + 6 * body;
    const double* c = d->subtree_com + 3 * m->body_rootid[body];
    const Vec3 alpha(cacc[0], cacc[1], cacc[2]);
    const Vec3 omega(cvel[0], cvel[1], cvel[2]);
    Vec3 r;
    for (int i = 0; i < 3; ++i) {
      foot_pos_[l][i] = d->xpos[3 * body + i];
      r[i] = d->xpos[3 * body + i] - c[i];
    }
    const Vec3 v_p = Vec3(cvel[3], cvel[4], cvel[5]) + omega.cross(r);
    // The world body's acceleration is -gravity in mj_rnePostConstraint: remove it.
    const Vec3 a_c = Vec3(cacc[3], cacc[4], cacc[5]) + Vec3(m->opt.gravity[0], m->opt.gravity[1], m->opt.gravity[2]);
    foot_jdqd_[l] = a_c + alpha.cross(r) + omega.cross(v_p);
  }
  // Foot velocities from the Jacobians (stride order).
  DofVector v;
  for (int i = 0; i < 3; ++i) {
    v[i] = s.base_lin_vel[i];
    v[3 + i] = s.base_ang_vel[i];
  }
  v.tail<kNumJoints>() = s.qd;
  for (size_t l = 0; l < static_cast<size_t>(kNumLegs); ++l) foot_vel_[l].noalias() = foot_jac_[l] * v;
}

}  // namespace stride::wbc
