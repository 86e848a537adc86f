#pragma once
// The one robot description of stride: loaded from the project's URDF with urdfdom, it feeds the
// planner (SRBD parameters, range of motion), the controller and the simulator's scene.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <stdexcept>
#include <string>

namespace stride::robot {

inline constexpr int kNumLegs = 4;
inline constexpr int kJointsPerLeg = 3;
inline constexpr int kNumJoints = kNumLegs * kJointsPerLeg;

// Leg order everywhere in stride (messages, planner, controller): LF RF LH RH.
enum class Leg : int { LF = 0, RF = 1, LH = 2, RH = 3 };
inline constexpr std::array<const char*, kNumLegs> kLegNames{"LF", "RF", "LH", "RH"};
// Joint order within a leg: HAA HFE KFE. Joint index = 3 * leg + j.
inline constexpr std::array<const char*, kJointsPerLeg> kJointSuffix{"HAA", "HFE", "KFE"};

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using LegJoints = Eigen::Vector3d;  // HAA HFE KFE angles of one leg
using JointVector = Eigen::Matrix<double, kNumJoints, 1>;

// A description that cannot be used: the message names the file and what is wrong.
class RobotDescriptionError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct JointLimits {
  double lower = 0.0;     // rad
  double upper = 0.0;     // rad
  double effort = 0.0;    // N m
  double velocity = 0.0;  // rad/s
};

// One leg's kinematic chain at zero angles, all in the base frame (frames are aligned with the
// base at zero angles, so each joint is a translation followed by a rotation about its axis).
struct LegGeometry {
  Vec3 haa_origin;                        // base -> HAA joint
  Vec3 hfe_offset;                        // HAA joint -> HFE joint
  Vec3 kfe_offset;                        // HFE joint -> KFE joint
  Vec3 foot_offset;                       // KFE joint -> foot sphere centre
  std::array<Vec3, kJointsPerLeg> axis;   // unit axes in the parent frame
  std::array<JointLimits, kJointsPerLeg> limits;
};

// Parameters of the single rigid body model used by the planner.
struct SrbdParameters {
  double mass = 0.0;              // kg, sum of all link masses
  Mat3 inertia_base = Mat3::Zero();  // kg m^2, composite inertia about the CoM, base frame, nominal stance
  Vec3 com_base = Vec3::Zero();   // m, CoM in the base frame at the nominal stance
  std::array<Vec3, kNumLegs> nominal_foot_base;  // m, foot sphere centres in the base frame, nominal stance
  double nominal_base_height = 0.0;  // m, base origin above the ground at the nominal stance (foot sphere touching)
};

class RobotDescription {
 public:
  // Loads and validates a URDF. Throws RobotDescriptionError naming the problem: missing file,
  // parse error, a missing or unexpected revolute joint, an axis that is not a unit x/y/z,
  // missing limits or masses.
  static RobotDescription fromUrdfFile(const std::string& path);
  static RobotDescription fromUrdfString(const std::string& xml, const std::string& source_name = "<string>");
  // The project's URDF (core/robot/urdf/anymal_c.urdf), located at build time.
  static std::string defaultUrdfPath();

  const std::string& urdfPath() const { return urdf_path_; }
  const std::string& urdfXml() const { return urdf_xml_; }
  const LegGeometry& leg(int leg) const { return legs_[static_cast<size_t>(leg)]; }
  const SrbdParameters& srbd() const { return srbd_; }
  double totalMass() const { return srbd_.mass; }
  double footRadius() const { return foot_radius_; }
  static std::string jointName(int joint_index);  // e.g. "LF_HAA"
  static std::string footName(int leg);            // e.g. "LF_FOOT"

  // Nominal standing joint angles (the pose the SRBD parameters are computed at).
  const JointVector& nominalJoints() const { return nominal_q_; }
  JointVector lowerLimits() const;
  JointVector upperLimits() const;
  JointVector torqueLimits() const;
  JointVector velocityLimits() const;

  // Forward kinematics of one leg: foot sphere centre in the base frame.
  Vec3 footPositionBase(int leg, const LegJoints& q) const;
  // d footPositionBase / dq (3x3).
  Mat3 footJacobianBase(int leg, const LegJoints& q) const;
  // Inverse kinematics: joint angles placing the foot centre at p_base, in the knee branch of
  // the nominal stance. Returns false (q untouched) when p_base is outside the workspace or
  // the solution violates the joint limits; tolerance in metres.
  bool inverseKinematics(int leg, const Vec3& p_base, LegJoints* q, double tol = 1e-9) const;

  // Composite body (all links) mass properties at a joint configuration: CoM and inertia about
  // the CoM, base frame.
  void compositeInertia(const JointVector& q, Vec3* com_base, Mat3* inertia_com_base) const;

 private:
  struct BodyInertia {
    double mass = 0.0;
    Vec3 com = Vec3::Zero();       // in the body frame
    Mat3 inertia = Mat3::Zero();   // about com, body frame axes
  };
  std::string urdf_path_;
  std::string urdf_xml_;
  std::array<LegGeometry, kNumLegs> legs_{};
  BodyInertia base_;
  std::array<std::array<BodyInertia, kJointsPerLeg>, kNumLegs> leg_bodies_{};  // hip, thigh, shank (+foot)
  double foot_radius_ = 0.0;
  JointVector nominal_q_ = JointVector::Zero();
  SrbdParameters srbd_;
};

}  // namespace stride::robot
