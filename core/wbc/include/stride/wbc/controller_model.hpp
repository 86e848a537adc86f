#pragma once
// The controller's own rigid-body model of the robot: an mjModel with a floating base built by
// stride_robot_mujoco from the one robot description (a separate instance from the simulator's). Each tick it is set to the
// measured state and gives the mass matrix, bias forces, foot positions, Jacobians and Jdot*qd,
// all from MuJoCo's functions, in stride's coordinate order (see types.hpp).
// MuJoCo's headers stay in the .cpp.

#include <stride/robot/mujoco_model.hpp>
#include <stride/wbc/types.hpp>

#include <memory>
#include <stdexcept>
#include <string>

struct mjModel_;
struct mjData_;

namespace stride::wbc {

class ControllerModelError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

using MassMatrix = Eigen::Matrix<double, kNumDofs, kNumDofs>;
using FootJacobian = Eigen::Matrix<double, 3, kNumDofs>;

class ControllerModel {
 public:
  // Builds the floating-base model (no ground, actuators or sensors; contacts and constraints
  // disabled: the controller model computes rigid-body terms only). `options` should match the
  // simulator's joint armature and damping. Throws ControllerModelError naming what is wrong.
  static std::unique_ptr<ControllerModel> build(const robot::RobotDescription& description,
                                                robot::MujocoBuildOptions options = {});
  // The project's URDF (RobotDescription::defaultUrdfPath()) or another file.
  static std::unique_ptr<ControllerModel> fromUrdfFile(const std::string& urdf_path);
  ~ControllerModel();
  ControllerModel(const ControllerModel&) = delete;
  ControllerModel& operator=(const ControllerModel&) = delete;

  // Sets the configuration and velocity and computes every term below. No allocation.
  void update(const WbcState& state);

  const MassMatrix& massMatrix() const { return mass_; }
  const DofVector& bias() const { return bias_; }  // Coriolis, centrifugal and gravity: M qdd + h = tau + J^T F
  const Vec3& footPosition(int leg) const { return foot_pos_[static_cast<size_t>(leg)]; }
  const Vec3& footVelocity(int leg) const { return foot_vel_[static_cast<size_t>(leg)]; }
  const FootJacobian& footJacobian(int leg) const { return foot_jac_[static_cast<size_t>(leg)]; }
  const Vec3& footJdotQd(int leg) const { return foot_jdqd_[static_cast<size_t>(leg)]; }
  double totalMass() const { return total_mass_; }
  double gravity() const { return gravity_; }  // m/s^2, magnitude

  // For tests: raw access (nq = 19, nv = 18 in MuJoCo's own order, which may differ from stride's).
  const mjModel_* mujocoModel() const { return model_; }
  mjData_* mujocoData() const { return data_; }
  int mujocoDofOfStrideJoint(int joint) const { return joint_dof_[static_cast<size_t>(joint)]; }
  int mujocoQposOfStrideJoint(int joint) const { return joint_qpos_[static_cast<size_t>(joint)]; }

 private:
  ControllerModel() = default;
  std::unique_ptr<robot::MujocoModel> mujoco_;
  robot::MjDataPtr data_ptr_;
  mjModel_* model_ = nullptr;
  mjData_* data_ = nullptr;
  std::array<int, kNumJoints> joint_qpos_{};
  std::array<int, kNumJoints> joint_dof_{};
  std::array<int, kNumLegs> foot_body_{};
  int base_qpos_ = 0, base_dof_ = 0;
  double total_mass_ = 0.0, gravity_ = 0.0;
  // Scratch in MuJoCo order, sized at load.
  std::unique_ptr<double[]> full_m_, jacp_, jacr_;
  std::array<int, kNumDofs> stride_to_mj_dof_{};
  MassMatrix mass_ = MassMatrix::Zero();
  DofVector bias_ = DofVector::Zero();
  FootArray foot_pos_ = zeroFeet(), foot_vel_ = zeroFeet(), foot_jdqd_ = zeroFeet();
  std::array<FootJacobian, kNumLegs> foot_jac_{};
};

}  // namespace stride::wbc
