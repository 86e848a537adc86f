#pragma once
// stride's MuJoCo model of the robot, built from the one URDF (RobotDescription), optionally
// inside a scene (ground plane, boxes). Used by the simulator (its physics) and by the
// whole-body controller (its own instance, for M, bias forces and foot Jacobians).
//
// Why an MJCF generator instead of MuJoCo's URDF import + mj_saveLastXML: the saved XML
// rounds every number to 6 digits, and mj_saveLastXML reads process-global state (a race
// when two threads build models). Here the URDF (parsed with urdfdom) is written as MJCF
// at full precision, with named geoms, then compiled from memory (VFS). A unit test checks
// the result body by body against MuJoCo's own URDF import.
//
// The MuJoCo types are only forward-declared: include <mujoco/mujoco.h> where you use them.

#include <stride/robot/robot_description.hpp>

#include <Eigen/Core>

#include <array>
#include <memory>
#include <string>
#include <vector>

struct mjModel_;
typedef struct mjModel_ mjModel;  // NOLINT: MuJoCo's own typedef, repeated
struct mjData_;
typedef struct mjData_ mjData;  // NOLINT

namespace stride::robot {

// Collision bits: robot geoms have contype 1 (conaffinity 2, or 3 with self_collision), terrain
// geoms contype 2 and conaffinity 1: robot meets terrain, terrain never meets terrain.
inline constexpr int kRobotContype = 1;
inline constexpr int kTerrainContype = 2;
inline constexpr int kTerrainConaffinity = 1;
// Geom groups: terrain (plane, boxes) in 0, robot geoms in 1, so mj_ray can skip the robot with
// geomgroup = {1, 0, 0, 0, 0, 0} (both groups are drawn by MuJoCo's default visual options).
inline constexpr int kTerrainGeomGroup = 0;
inline constexpr int kRobotGeomGroup = 1;

// A static box of the terrain: centre and full extents in metres, yaw about z in radians.
struct TerrainBox {
  Vec3 center = Vec3::Zero();
  Vec3 size = Vec3::Ones();
  double yaw = 0.0;
};

struct MujocoBuildOptions {
  bool floating_base = true;        // freejoint on the base (false: base welded to the world)
  bool ground_plane = false;        // the plane z = 0
  std::vector<TerrainBox> boxes;    // static terrain boxes
  bool actuators = true;            // 12 motors, gear 1, ctrl limited to the URDF effort (80 N m)
  bool imu_sensors = true;          // site "imu" at the base origin: framequat, gyro, accelerometer
  bool self_collision = false;      // robot geoms colliding with each other (off: legs pass through)
  double timestep = 0.0005;         // s
  double friction = 0.8;            // sliding friction of feet and terrain
  // Contact softness: time constant 5 ms (>= 2 timesteps at 0.5 ms), critically damped; a
  // 52 kg robot standing sinks about 1 mm with this impedance (checked in the tests).
  std::array<double, 2> solref{0.005, 1.0};
  std::array<double, 5> solimp{0.9, 0.95, 0.001, 0.5, 2.0};
  double joint_armature = 0.0;      // kg m^2 reflected rotor inertia (URDF has none)
  double joint_damping = 0.0;       // N m s / rad passive damping
  int offscreen_width = 1280;       // <visual><global offwidth offheight/> for headless rendering
  int offscreen_height = 720;
};

// Where each stride quantity lives in MuJoCo's arrays. Joint arrays are in stride's order
// (LF RF LH RH x HAA HFE KFE, index 3*leg+j): never index MuJoCo arrays by guesswork.
struct MujocoIndex {
  std::array<int, kNumJoints> joint_id{};     // mjModel joint id
  std::array<int, kNumJoints> qpos_adr{};     // d->qpos[qpos_adr[i]] = angle of stride joint i
  std::array<int, kNumJoints> dof_adr{};      // d->qvel / qfrc_* index of stride joint i
  std::array<int, kNumJoints> actuator_id{};  // d->ctrl index, -1 without actuators
  int base_body = -1;
  int base_qpos_adr = -1;  // floating base: qpos[adr..adr+2] position, [adr+3..adr+6] quat w x y z
  int base_dof_adr = -1;   // floating base: qvel[adr..adr+2] world linear, [adr+3..adr+5] base-frame angular
  std::array<int, kNumLegs> foot_body{};
  std::array<int, kNumLegs> foot_geom{};   // the foot contact spheres
  int ground_geom = -1;                    // plane, -1 if none
  std::vector<int> terrain_geoms;          // the boxes, in the order given
  int imu_site = -1;
  int imu_quat_adr = -1;  // d->sensordata offsets (4, 3, 3 values), -1 without sensors
  int imu_gyro_adr = -1;
  int imu_acc_adr = -1;

  bool isFootGeom(int geom) const;
  bool isRobotGeom(const mjModel* m, int geom) const;  // any geom on a robot body
};

struct MjModelDeleter {
  void operator()(mjModel* m) const;
};
struct MjDataDeleter {
  void operator()(mjData* d) const;
};
using MjModelPtr = std::unique_ptr<mjModel, MjModelDeleter>;
using MjDataPtr = std::unique_ptr<mjData, MjDataDeleter>;

class MujocoModelError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class MujocoModel {
 public:
  // Builds and compiles the model. Throws MujocoModelError (URDF parse failure, a link or
  // joint the robot description does not have, a geometry type that is not a box, cylinder
  // or sphere, MuJoCo compile errors with its message).
  static MujocoModel build(const RobotDescription& description, const MujocoBuildOptions& options = {});

  const mjModel* model() const { return model_.get(); }
  mjModel* model() { return model_.get(); }
  const MujocoIndex& index() const { return index_; }
  const std::string& xml() const { return xml_; }  // the MJCF that was compiled
  const MujocoBuildOptions& options() const { return options_; }

  MjDataPtr makeData() const;

  // Stride-ordered access to a state.
  void setJoints(mjData* d, const JointVector& q, const JointVector& qd = JointVector::Zero()) const;
  JointVector jointPositions(const mjData* d) const;
  JointVector jointVelocities(const mjData* d) const;
  // Base pose (position, quaternion w x y z) and twist (world linear, base-frame angular, as
  // MuJoCo's free joint has it). Floating base only; throws otherwise.
  void setBase(mjData* d, const Vec3& pos, const Eigen::Quaterniond& quat, const Vec3& lin_vel_world = Vec3::Zero(),
               const Vec3& ang_vel_base = Vec3::Zero()) const;
  Vec3 basePosition(const mjData* d) const;
  Eigen::Quaterniond baseQuaternion(const mjData* d) const;

 private:
  MjModelPtr model_;
  MujocoIndex index_;
  std::string xml_;
  MujocoBuildOptions options_;
};

// The MJCF text for a description and options (what build() compiles); exposed for tools.
std::string makeMujocoXml(const RobotDescription& description, const MujocoBuildOptions& options);

}  // namespace stride::robot
